#include "io/list_file.hpp"

#include <filesystem>
#include <sstream>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::io {

const std::string& ListLine::input(size_t i) const {
  const std::string& f = fields.at(i);
  check(std::filesystem::exists(f), where + ": no such file: " + f);
  return f;
}

std::vector<ListLine> read_list_file(const std::string& path, size_t min_fields, size_t max_fields,
                                     const std::string& usage) {
  std::istringstream in(read_file(path));
  std::vector<ListLine> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    std::istringstream words(line);  // splits on blanks, tabs and the CR of a CRLF line
    std::vector<std::string> w;
    for (std::string x; words >> x;) w.push_back(x);
    if (w.empty() || w[0][0] == '#') continue;
    const std::string where = path + ":" + std::to_string(n);
    check(w.size() >= min_fields && w.size() <= max_fields, where + ": expected " + usage);
    out.push_back({where, std::move(w)});
  }
  check(!out.empty(), path + ": no entries listed");
  return out;
}

}  // namespace casg::io
