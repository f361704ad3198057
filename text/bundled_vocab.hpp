#pragma once
// Where the CLIP vocabulary that ships with casg (data/clip, MIT) is: beside an installed binary
// (<prefix>/share/casg/clip/, wherever the prefix was put at install time), else in the source
// tree the binary was built from. Errors name both places.
#include <filesystem>

namespace casg::text {

std::filesystem::path bundled_clip_vocab();

}  // namespace casg::text
