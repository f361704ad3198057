#pragma once
// What the runtime reads from a kernel's SPIR-V at pipeline creation: its bindings (how many,
// which ones are texel buffers, which ones the shader declares readonly / writeonly) and whether
// it uses subgroup operations. A plain walk over the instruction words, no reflection library: the
// handful of opcodes involved are fixed by the SPIR-V specification.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace casg::vk {

struct BindingAccess {
  bool non_writable = false;  // GLSL readonly: the shader never writes it
  bool non_readable = false;  // GLSL writeonly: the shader never reads it
  // A uniform texel buffer (GLSL [u]samplerBuffer, read with texelFetch), not a storage buffer:
  // read-only, bound through a buffer view (Sequence::dispatch).
  bool texels = false;
};

struct ShaderInterface {
  std::vector<BindingAccess> bindings;  // by binding number, 0 .. N-1 of set 0
  bool subgroups = false;               // declares a GroupNonUniform* capability
};

ShaderInterface reflect(const uint32_t* words, size_t count);

}  // namespace casg::vk
