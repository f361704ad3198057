#!/usr/bin/env bash
# Every C++ and GLSL file git tracks must be as .clang-format says (CONTRIBUTING.md): prints the
# files that are not, and fails. `clang-format -i FILE` mends one.
set -euo pipefail
cd "$(dirname "$0")/.."
git ls-files -z -- '*.cpp' '*.hpp' '*.h' '*.c' '*.cc' '*.comp' '*.glsl' |
  xargs -0 clang-format --dry-run -Werror
echo "check_format: every C++ and GLSL file is formatted"
