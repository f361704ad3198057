#include "text/bundled_vocab.hpp"

#include <system_error>

#include "core/error.hpp"

namespace casg::text {

namespace fs = std::filesystem;

fs::path bundled_clip_vocab() {
  const fs::path name = "bpe_simple_vocab_16e6.txt.gz";
  // An install puts the binary in <prefix>/bin and the data in <prefix>/share/casg.
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  const fs::path installed = exe.parent_path().parent_path() / "share/casg/clip" / name;
  if (!ec && fs::is_regular_file(installed, ec)) return installed;
  const fs::path source = fs::path(CASG_SOURCE_DATA) / "clip" / name;
  if (fs::is_regular_file(source, ec)) return source;
  fail("the bundled CLIP vocabulary is in neither " + installed.string() + " nor " +
       source.string() + ": pass --clip-tokenizer");
}

}  // namespace casg::text
