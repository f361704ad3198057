#include "runtime/shader_registry.hpp"

#include <string>

#include "core/error.hpp"

namespace casg::vk {

const EmbeddedShader& find_shader(std::string_view name) {
  for (const auto& s : embedded_shaders())
    if (name == s.name) return s;
  fail("no embedded shader named '" + std::string(name) + "'");
}

}  // namespace casg::vk
