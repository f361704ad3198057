// BVH text: parsed, and when accepted, written back and parsed again (the writer must take
// whatever the reader accepts).
#include "fuzz/fuzz_input.hpp"
#include "motion/bvh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  casg::fuzz::refuse_cleanly([&] {
    const casg::motion::Motion m =
        casg::motion::parse_bvh(casg::fuzz::bytes(data, size), "fuzz.bvh");
    casg::motion::parse_bvh(casg::motion::format_bvh(m, 6), "fuzz-written.bvh");
  });
  return 0;
}
