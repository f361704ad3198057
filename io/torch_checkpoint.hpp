#pragma once
// PyTorch zip checkpoints (torch.save since 1.6; pytorch_model.bin, .pt, .pth): a zip archive
// holding <archive>/data.pkl, a pickle of the state dict whose tensors refer to storages by
// key, and <archive>/data/<key>, the raw storage bytes. torch writes entries uncompressed
// ("stored"), so storages are viewed in the memory map directly; that is why the zip directory
// is parsed here instead of going through a decompressing zip library.
#include "io/weights.hpp"

namespace casg::io {

// Tensors by name. Nested dicts ({"model": {...}}) are flattened with '.'; non-tensor values
// (hyper-parameters, optimizer counters) are skipped.
TensorMap parse_torch_checkpoint(const MappedFile& file);

}  // namespace casg::io
