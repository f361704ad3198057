#pragma once
// The SPIR-V of every shader variant, compiled at build time and embedded (cmake/Shaders.cmake).
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

namespace casg::vk {

struct EmbeddedShader {
  const char* name;  // kernel name: the shader file's stem plus its variant suffix
  const uint32_t* words;
  size_t word_count;
};

const std::vector<EmbeddedShader>& embedded_shaders();     // generated
const EmbeddedShader& find_shader(std::string_view name);  // throws casg::Error if unknown

}  // namespace casg::vk
