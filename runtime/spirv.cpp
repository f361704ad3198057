#include "runtime/spirv.hpp"

#include <map>

namespace casg::vk {
namespace {

// Opcodes and enumerants of the SPIR-V registry.
constexpr uint32_t kOpCapability = 17, kOpTypeImage = 25, kOpTypeSampledImage = 27,
                   kOpTypeStruct = 30, kOpTypePointer = 32, kOpVariable = 59, kOpDecorate = 71,
                   kOpMemberDecorate = 72;
constexpr uint32_t kDimBuffer = 5;
constexpr uint32_t kDecorationBinding = 33, kDecorationNonWritable = 24,
                   kDecorationNonReadable = 25;
// GroupNonUniform, ...Vote, ...Arithmetic, ...Ballot, ...Shuffle, ...ShuffleRelative,
// ...Clustered, ...Quad.
constexpr uint32_t kFirstSubgroupCapability = 61, kLastSubgroupCapability = 68;

struct Decorations {
  bool non_writable = false, non_readable = false;
};

}  // namespace

ShaderInterface reflect(const uint32_t* words, size_t count) {
  ShaderInterface out;
  std::map<uint32_t, uint32_t> binding_of;  // variable id -> binding
  std::map<uint32_t, Decorations> on_id;    // variable id -> its own decorations
  std::map<uint32_t, std::map<uint32_t, Decorations>> on_member;  // struct id -> member -> ...
  std::map<uint32_t, uint32_t> members;                           // struct id -> member count
  std::map<uint32_t, uint32_t> pointee;    // pointer type id -> pointee type id
  std::map<uint32_t, uint32_t> type_of;    // variable id -> pointer type id
  std::map<uint32_t, uint32_t> image_of;   // sampled image type id -> image type id
  std::map<uint32_t, uint32_t> image_dim;  // image type id -> Dim
  auto note = [](Decorations& d, uint32_t decoration) {
    if (decoration == kDecorationNonWritable) d.non_writable = true;
    if (decoration == kDecorationNonReadable) d.non_readable = true;
  };
  for (size_t i = 5; i < count;) {  // words 0..4 are the header
    const uint32_t op = words[i] & 0xffff, len = words[i] >> 16;
    if (len == 0 || i + len > count) break;
    const uint32_t* w = words + i;
    if (op == kOpCapability && len >= 2)
      out.subgroups |= w[1] >= kFirstSubgroupCapability && w[1] <= kLastSubgroupCapability;
    else if (op == kOpDecorate && len >= 4 && w[2] == kDecorationBinding)
      binding_of[w[1]] = w[3];
    else if (op == kOpDecorate && len >= 3)
      note(on_id[w[1]], w[2]);
    else if (op == kOpMemberDecorate && len >= 4)
      note(on_member[w[1]][w[2]], w[3]);
    else if (op == kOpTypeStruct && len >= 2)
      members[w[1]] = len - 2;
    else if (op == kOpTypeImage && len >= 4)
      image_dim[w[1]] = w[3];
    else if (op == kOpTypeSampledImage && len >= 3)
      image_of[w[1]] = w[2];
    else if (op == kOpTypePointer && len >= 4)
      pointee[w[1]] = w[3];
    else if (op == kOpVariable && len >= 4)
      type_of[w[2]] = w[1];
    i += len;
  }
  for (const auto& [var, binding] : binding_of) {
    if (out.bindings.size() <= binding) out.bindings.resize(binding + 1);
    Decorations d = on_id[var];
    // glslang puts readonly / writeonly on every member of the block: the binding has the
    // property when all of its members do.
    const auto ptr = type_of.find(var);
    const auto block = ptr == type_of.end() ? pointee.end() : pointee.find(ptr->second);
    if (block != pointee.end() && members.count(block->second)) {
      const uint32_t n = members[block->second];
      const auto& m = on_member[block->second];
      auto all = [&](bool Decorations::*flag) {
        if (n == 0) return false;
        for (uint32_t k = 0; k < n; ++k) {
          const auto it = m.find(k);
          if (it == m.end() || !(it->second.*flag)) return false;
        }
        return true;
      };
      d.non_writable |= all(&Decorations::non_writable);
      d.non_readable |= all(&Decorations::non_readable);
    }
    bool texels = false;
    if (block != pointee.end()) {
      const auto sampled = image_of.find(block->second);
      const uint32_t image = sampled == image_of.end() ? block->second : sampled->second;
      const auto dim = image_dim.find(image);
      texels = dim != image_dim.end() && dim->second == kDimBuffer;
    }
    out.bindings[binding] = {d.non_writable || texels, d.non_readable, texels};
  }
  return out;
}

}  // namespace casg::vk
