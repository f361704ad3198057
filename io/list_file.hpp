#pragma once
// The one reader of a --list file (casg generate, casg eval): one entry per line, its fields
// separated by blanks or tabs. A line's trailing whitespace and a Windows CR are not part of its
// last field, and blank lines and '#' comments (indented or not) are skipped, so that a list
// written by any editor means what it shows. Errors name the list and the line:
// "list.txt:3: no such file: x.wav".
#include <string>
#include <vector>

namespace casg::io {

struct ListLine {
  std::string where;  // "list.txt:3", the prefix of every error about this line
  std::vector<std::string> fields;
  // Field i, which must name a file that exists.
  const std::string& input(size_t i) const;
};

// The entries of `path`, each of `min_fields` to `max_fields` fields (`usage` shows the form, as
// "'<audio> <out.bvh>'"). A list with no entry is an error.
std::vector<ListLine> read_list_file(const std::string& path, size_t min_fields, size_t max_fields,
                                     const std::string& usage);

}  // namespace casg::io
