#pragma once
// The text casg eval prints: one clip's numbers as a table, or a list's per-clip rows and mean.
// The same numbers go to --json; these only lay them out.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace casg::eval {

std::string clip_table(const nlohmann::json& report);
std::string list_table(const std::vector<nlohmann::json>& reports, const nlohmann::json& mean);

}  // namespace casg::eval
