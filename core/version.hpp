#pragma once
// The project version (CMake's project(VERSION)), with the git commit when built from a
// checkout: "0.2.0 (git 63656c7a1b2c)", "-dirty" appended for uncommitted changes. Its
// definition is generated at every build (cmake/version.cmake) into the casg binary.
namespace casg {

const char* version();

}  // namespace casg
