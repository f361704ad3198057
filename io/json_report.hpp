#pragma once
// JSON reports (eval --json, bench --json) written only when every number is finite: nlohmann
// writes NaN and inf as null, a score that silently vanishes from the file.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace casg::io {

// Fails at the first NaN or infinite number, naming its place: "r.json: clips[0].beat_align is
// nan". `what` opens the message.
void check_finite_json(const nlohmann::json& j, const std::string& what);

// check_finite_json, then the report indented by `indent`, atomically.
void write_json_report(const std::filesystem::path& path, const nlohmann::json& j, int indent = 2);

}  // namespace casg::io
