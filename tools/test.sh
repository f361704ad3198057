#!/usr/bin/env bash
# The whole suite, as CI runs it (.ci/run): installs what is missing, checks the formatting
# (tools/check_format.sh), builds and runs every test
# (build/, with MPI: tests/dist runs the binary on 2 ranks), checks the installed library
# (tools/check_install.sh), then builds the same suite with AddressSanitizer +
# UndefinedBehaviorSanitizer (build-asan/, -DCASG_SANITIZE=ON) and runs it again. A sanitizer
# report fails the test that triggered it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
# Every C++ and GLSL file as .clang-format says (CONTRIBUTING.md).
bash tools/check_format.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCASG_NATIVE=ON -DCASG_MPI=ON -DCASG_PYTHON=ON -DPython3_EXECUTABLE=/usr/bin/python3
cmake --build build -j2
(cd build && ctest --output-on-failure -j2)
# The library as installed: examples/ built against the package (static, then shared).
bash tools/check_install.sh build
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Release -DCASG_NATIVE=ON -DCASG_MPI=ON -DCASG_SANITIZE=ON
cmake --build build-asan -j2
# Leaks inside the Vulkan loader and Mesa (lavapipe, LLVM's JIT) are theirs, not casg's:
# tools/lsan.supp names those libraries only. The reruns of whole areas (Staging.*: the same
# tests through staging copies; Determinism.*: at other thread counts) and the learnability
# benchmark's training run the code the sanitized tests already run, at five to ten times the
# Release cost: the Release run above holds them, and CI's time goes to distinct code here.
(cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
   LSAN_OPTIONS=suppressions="$PWD/../tools/lsan.supp":print_suppressions=0 \
   UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
   ctest --output-on-failure -j2 -E '^(Staging|Determinism|Learnability)\.')
