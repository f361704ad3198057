#!/usr/bin/env bash
# Builds the libFuzzer harnesses (fuzz/, clang + ASan + UBSan) and runs each for N minutes,
# two at a time, seeded from the committed corpus fuzz/corpus/<format>/. A finding (crash,
# sanitizer report, leak, an exception other than casg::Error, more than 2 GB of memory, an
# input taking over 10 s) stops that harness and is saved under build-fuzz/findings/<harness>/;
# reproduce it with `build-fuzz/fuzz/<harness> FILE`. New inputs the fuzzer found go to
# build-fuzz/corpus/<harness>/, not into the committed seeds.
#
#   bash tools/fuzz.sh [MINUTES=10] [HARNESS ...]     # default: every harness
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=${1:-10}
shift || true
all=(bvh wav npy safetensors torch transcript config cache_index checkpoint)
harnesses=("$@")
[ $# -gt 0 ] || harnesses=("${all[@]}")

if ! command -v clang++ > /dev/null; then  # libFuzzer comes with Debian's clang
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends clang
fi
CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=Release -DCASG_FUZZ=ON -DCASG_NATIVE=OFF > /dev/null
cmake --build build-fuzz -j2 --target fuzzers > /dev/null

run_one() {
  local h=$1 seeds=fuzz/corpus/$1
  [ -d "$seeds" ] || { echo "$h: no seeds at $seeds"; return 1; }
  mkdir -p "build-fuzz/corpus/$h" "build-fuzz/findings/$h"
  local log=build-fuzz/findings/$h/fuzz.log
  if ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 \
     build-fuzz/fuzz/fuzz_"$h" -max_total_time=$((minutes * 60)) -rss_limit_mb=2048 -timeout=10 \
       -print_final_stats=1 -artifact_prefix="build-fuzz/findings/$h/" \
       "build-fuzz/corpus/$h" "$seeds" > "$log" 2>&1; then
    echo "$h: no finding in $minutes min ($(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$') runs, $(ls "build-fuzz/corpus/$h" | wc -l) new corpus inputs)"
  else
    echo "$h: FINDING, see $log and build-fuzz/findings/$h/"
    return 1
  fi
}

status=0
pids=()
for h in "${harnesses[@]}"; do
  run_one "$h" &
  pids+=($!)
  if [ ${#pids[@]} -ge 2 ]; then
    wait "${pids[0]}" || status=1
    pids=("${pids[@]:1}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || status=1; done
exit $status
