#pragma once
// safetensors: u64 little-endian header length N, N bytes of JSON
// {name: {dtype, shape, data_offsets: [begin, end]}, "__metadata__": {...}}, then the raw
// little-endian C-order data, offsets relative to its start.
#include "io/weights.hpp"

namespace casg::io {

TensorMap parse_safetensors(const MappedFile& file);

// Writing: io/safetensors_writer.hpp.

}  // namespace casg::io
