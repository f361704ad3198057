#!/usr/bin/env bash
# The library as a user gets it (tools/test.sh runs this after the Release suite): install a
# build into a temporary prefix, build examples/generate.c against it with find_package(casg)
# and with pkg-config, and generate gestures with both and with examples/generate.py (the
# installed Python package, when the build has CASG_PYTHON). Then the same for a shared
# libcasg.so built as an install would be (CASG_SHARED=ON, CASG_NATIVE off, no tests:
# build-shared/, the library component only).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
wav=data/zeggs/067_Speech_2_x_1_0.wav
casg="$tmp/static/bin/casg"

check_library() {
  local prefix=$1 name=$2
  cmake -S examples -B "$tmp/example-$name" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
  cmake --build "$tmp/example-$name" > /dev/null
  "$tmp/example-$name/generate" "$tmp/model" "$wav" "$tmp/$name.bvh"
  "$casg" motion info "$tmp/$name.bvh" | head -2
  # pkg-config: a static link needs --static (the internal archives and the system libraries).
  local pc_flags=(--cflags --libs)
  [ "$name" = static ] && pc_flags+=(--static)
  cc -std=c99 examples/generate.c -o "$tmp/generate-pc-$name" \
     $(PKG_CONFIG_PATH="$prefix/lib/pkgconfig" pkg-config "${pc_flags[@]}" casg) -Wl,-rpath,"$prefix/lib"
  "$tmp/generate-pc-$name" "$tmp/model" "$wav" "$tmp/$name-pc.bvh"
  cmp "$tmp/$name.bvh" "$tmp/$name-pc.bvh"
  echo "check_install: $name library: the find_package and pkg-config builds generate the same BVH"
}

cmake --install "$build" --prefix "$tmp/static" > /dev/null
"$casg" --version
# A small model with random weights, from the installed CLI: the point is the plumbing.
"$casg" init --preset casg-small --skeleton data/zeggs/067_Speech_2_x_1_0.bvh --out "$tmp/model" > /dev/null
check_library "$tmp/static" static
python_package=$(echo "$tmp"/static/lib/python3*/dist-packages)
if [ -d "$python_package/casg" ]; then
  PYTHONPATH="$python_package" /usr/bin/python3 examples/generate.py "$tmp/model" "$wav" "$tmp/python.bvh"
  "$casg" motion info "$tmp/python.bvh" | head -2
fi

cmake -S . -B build-shared -DCMAKE_BUILD_TYPE=Release -DCASG_SHARED=ON -DCASG_BUILD_TESTS=OFF > /dev/null
cmake --build build-shared -j2 --target casg_capi > /dev/null
cmake --install build-shared --prefix "$tmp/shared" --component library > /dev/null
# libcasg.so exports the C API and nothing else.
if nm -D --defined-only "$tmp/shared/lib/libcasg.so" | grep -v ' casg_'; then
  echo "check_install: libcasg.so exports symbols outside the C API (above)" >&2
  exit 1
fi
check_library "$tmp/shared" shared
