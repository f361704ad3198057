#include "motion/bvh.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <unordered_set>
#include <vector>

#include "core/error.hpp"
#include "core/finite.hpp"
#include "io/atomic_file.hpp"

namespace casg::motion {

std::string channel_name(Channel c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition",
                                "Xrotation", "Yrotation", "Zrotation"};
  return names[static_cast<int>(c)];
}

std::vector<Channel> zyx_channels(bool root) {
  std::vector<Channel> c;
  if (root) c = {Channel::Xposition, Channel::Yposition, Channel::Zposition};
  c.insert(c.end(), {Channel::Zrotation, Channel::Yrotation, Channel::Xrotation});
  return c;
}

int Skeleton::find(std::string_view name) const {
  for (int j = 0; j < size(); ++j)
    if (joints[j].name == name) return j;
  return -1;
}

void Skeleton::finish() {
  channel_count = 0;
  for (Joint& j : joints) {
    j.first_channel = channel_count;
    int rot_axes[3], rot = 0;
    for (int n = 0; n < 3; ++n) j.position_index[n] = j.rotation_index[n] = -1;
    for (size_t c = 0; c < j.channels.size(); ++c) {
      const int kind = static_cast<int>(j.channels[c]);
      const int index = channel_count + static_cast<int>(c);
      if (kind < 3) {
        j.position_index[kind] = index;
      } else {
        check(rot < 3, "joint " + j.name + ": more than three rotation channels");
        rot_axes[rot] = kind - 3;
        j.rotation_index[rot++] = index;
      }
    }
    const bool pos_ok = (j.position_index[0] >= 0) == (j.position_index[1] >= 0) &&
                        (j.position_index[1] >= 0) == (j.position_index[2] >= 0);
    check(pos_ok, "joint " + j.name + ": needs all three position channels or none");
    check(rot == 0 || rot == 3, "joint " + j.name + ": needs all three rotation channels or none");
    if (rot == 3) j.rotation_order = euler_order_from_axes(rot_axes[0], rot_axes[1], rot_axes[2]);
    channel_count += static_cast<int>(j.channels.size());
  }
}

namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

// Parses one number token; BVH exporters write plain decimals, exponents and a leading '+'.
bool parse_number(std::string_view tok, double& out) {
  if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
  const char* end = tok.data() + tok.size();
  auto [ptr, ec] = std::from_chars(tok.data(), end, out);
  return ec == std::errc() && ptr == end && std::isfinite(out);
}

// Far beyond any body (BEAT 75 joints, SMPL-X 55, chains of ~10), small enough that the
// recursive parse and write stay shallow and a hostile file cannot make them quadratic.
constexpr int kMaxJoints = 10000;
constexpr int kMaxJointDepth = 256;

class Parser {
 public:
  Parser(std::string_view text, const std::string& name) : text_(text), name_(name) {}

  Motion parse() {
    Motion m;
    expect("HIERARCHY");
    const auto [root, root_line] = next();
    if (root != "ROOT") error(root_line, "expected ROOT, found '" + std::string(root) + "'");
    parse_joint(m.skeleton, -1, root_line, 1);
    auto [tok, line] = next();
    if (tok == "}") error(line, "unbalanced braces: '}' without a matching '{'");
    if (tok == "ROOT") error(line, "more than one ROOT is not supported");
    if (tok != "MOTION") error(line, "expected MOTION, found '" + std::string(tok) + "'");
    m.skeleton.finish();

    expect("Frames:");
    const double frames = number("frame count");
    if (frames < 0 || frames != std::floor(frames) || frames > 1e9)
      error(last_line_, "Frames: must be a whole number >= 0");
    m.frames = static_cast<int>(frames);
    expect("Frame");
    expect("Time:");
    m.frame_time = number("frame time");
    if (!(m.frame_time > 0)) error(last_line_, "Frame Time: must be positive");
    skip_rest_of_line();
    read_frames(m);
    return m;
  }

 private:
  [[noreturn]] void error(int line, const std::string& msg) const {
    fail(name_ + ":" + std::to_string(line) + ": " + msg);
  }

  std::pair<std::string_view, int> next() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    const size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    last_line_ = line_;
    return {text_.substr(start, pos_ - start), line_};
  }

  void expect(std::string_view want) {
    auto [tok, line] = next();
    if (tok.empty()) error(line, "file ends where '" + std::string(want) + "' was expected");
    if (tok != want)
      error(line, "expected '" + std::string(want) + "', found '" + std::string(tok) + "'");
  }

  double number(const std::string& what) {
    auto [tok, line] = next();
    double v;
    if (tok.empty()) error(line, "file ends where the " + what + " was expected");
    if (!parse_number(tok, v)) error(line, what + ": '" + std::string(tok) + "' is not a number");
    return v;
  }

  glm::dvec3 vec3(const std::string& what) {
    glm::dvec3 v;
    for (int n = 0; n < 3; ++n) v[n] = number(what);
    return v;
  }

  void parse_joint(Skeleton& sk, int parent, int open_line, int depth) {
    auto [name, name_line] = next();
    if (name.empty() || name == "{") error(name_line, "joint without a name");
    if (!names_.insert(name).second)
      error(name_line, "duplicate joint name '" + std::string(name) + "'");
    if (sk.size() >= kMaxJoints)
      error(name_line, "more than " + std::to_string(kMaxJoints) + " joints");
    if (depth > kMaxJointDepth)
      error(name_line, "joint '" + std::string(name) + "' is nested more than " +
                           std::to_string(kMaxJointDepth) + " levels deep");
    const int index = sk.size();
    sk.joints.push_back(Joint{});
    sk.joints[index].name = std::string(name);
    sk.joints[index].parent = parent;
    expect("{");
    bool seen_channels = false;
    for (;;) {
      auto [tok, line] = next();
      if (tok.empty())
        error(line, "unbalanced braces: joint '" + sk.joints[index].name + "' opened at line " +
                        std::to_string(open_line) + " is never closed");
      if (tok == "}") return;
      if (tok == "MOTION")
        error(line, "unbalanced braces: joint '" + sk.joints[index].name + "' opened at line " +
                        std::to_string(open_line) + " is not closed before MOTION");
      if (tok == "OFFSET") {
        sk.joints[index].offset = vec3("OFFSET value");
      } else if (tok == "CHANNELS") {
        if (seen_channels)
          error(line, "second CHANNELS line for joint '" + sk.joints[index].name + "'");
        seen_channels = true;
        parse_channels(sk.joints[index], line);
      } else if (tok == "JOINT") {
        parse_joint(sk, index, line, depth + 1);
      } else if (tok == "End") {
        expect("Site");
        expect("{");
        expect("OFFSET");
        sk.joints[index].has_end_site = true;
        sk.joints[index].end_site = vec3("End Site OFFSET value");
        auto [close, close_line] = next();
        if (close != "}")
          error(close_line,
                "unbalanced braces: End Site of '" + sk.joints[index].name + "' is not closed");
      } else if (tok == "{") {
        error(line, "unbalanced braces: unexpected '{'");
      } else {
        error(line,
              "unexpected '" + std::string(tok) + "' in joint '" + sk.joints[index].name + "'");
      }
    }
  }

  void parse_channels(Joint& j, int line) {
    const double count = number("channel count");
    if (count < 0 || count > 6 || count != std::floor(count))
      error(line, "CHANNELS count must be 0 to 6, found " + std::to_string(count));
    bool seen[6] = {};
    int positions = 0, rotations = 0;
    for (int c = 0; c < static_cast<int>(count); ++c) {
      auto [tok, tline] = next();
      int kind = -1;
      for (int k = 0; k < 6; ++k)
        if (tok == channel_name(static_cast<Channel>(k))) kind = k;
      if (kind < 0) error(tline, "unknown channel name '" + std::string(tok) + "'");
      if (seen[kind]) error(tline, "channel " + std::string(tok) + " listed twice");
      seen[kind] = true;
      (kind < 3 ? positions : rotations)++;
      j.channels.push_back(static_cast<Channel>(kind));
    }
    if (positions != 0 && positions != 3)
      error(line, "joint '" + j.name + "' needs all three position channels or none");
    if (rotations != 0 && rotations != 3)
      error(line, "joint '" + j.name + "' needs all three rotation channels or none");
  }

  void skip_rest_of_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') {
      if (!is_space(text_[pos_])) error(line_, "unexpected text after Frame Time");
      ++pos_;
    }
  }

  // Frame rows are line-based: row f must be one line of exactly channel_count numbers.
  void read_frames(Motion& m) {
    const int width = m.skeleton.channel_count;
    // Every value takes at least a byte: a header cannot ask for more values than there are
    // bytes left (checked before allocating: 'Frames: 100000000' in a 130-byte file), so the
    // rows never take more than 8x the file's size.
    const size_t left = text_.size() - pos_, values = static_cast<size_t>(m.frames) * size_t(width);
    if (values > left)
      error(line_, "'Frames: " + std::to_string(m.frames) + "' of " + std::to_string(width) +
                       " channels cannot fit in the " + std::to_string(left) +
                       " bytes left in the file");
    m.values.resize(values);
    double* out = m.values.data();
    int frame = 0;
    while (pos_ < text_.size()) {
      if (text_[pos_] == '\n') {
        ++line_;
        ++pos_;
      }
      size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      std::string_view row = text_.substr(pos_, end - pos_);
      pos_ = end;
      // Split the row into numbers in place.
      size_t i = 0;
      int count = 0;
      while (true) {
        while (i < row.size() && is_space(row[i])) ++i;
        if (i >= row.size()) break;
        size_t j = i;
        while (j < row.size() && !is_space(row[j])) ++j;
        std::string_view tok = row.substr(i, j - i);
        if (count == 0 && frame >= m.frames)
          error(line_, "more frame rows than 'Frames: " + std::to_string(m.frames) + "'");
        double v;
        if (!parse_number(tok, v))
          error(line_,
                "frame " + std::to_string(frame) + ": '" + std::string(tok) + "' is not a number");
        if (count < width) out[static_cast<size_t>(frame) * width + count] = v;
        ++count;
        i = j;
      }
      if (count == 0) continue;  // blank line
      if (count != width)
        error(line_, "frame " + std::to_string(frame) + " has " + std::to_string(count) +
                         " values, the skeleton has " + std::to_string(width) + " channels");
      ++frame;
    }
    if (frame < m.frames)
      error(line_, "file ends after " + std::to_string(frame) + " frames, 'Frames:' says " +
                       std::to_string(m.frames));
  }

  std::string_view text_;
  const std::string& name_;
  std::unordered_set<std::string_view> names_;  // views into text_: duplicate names in O(1)
  size_t pos_ = 0;
  int line_ = 1, last_line_ = 1;
};

// The longest number append_number writes: a sign, the 309 integer digits of DBL_MAX, the point
// and kMaxBvhDecimals decimals (the shortest form is far shorter).
constexpr size_t kMaxNumberChars = 1 + 309 + 1 + kMaxBvhDecimals;

// decimals < 0: the shortest text that reads back as the same double. v is finite and decimals
// at most kMaxBvhDecimals (format_bvh checked both), so the buffer always holds the number.
void append_number(std::string& s, double v, int decimals) {
  char buf[kMaxNumberChars];
  auto [ptr, ec] =
      decimals < 0 ? std::to_chars(buf, buf + sizeof buf, v)
                   : std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  check(ec == std::errc(), "BVH writer: a number does not fit its buffer");
  s.append(buf, ptr);
}

}  // namespace

void check_finite_motion(const Motion& m) {
  check(std::isfinite(m.frame_time) && m.frame_time > 0,
        "the frame time " + std::to_string(m.frame_time) + " is not a positive number");
  const Skeleton& sk = m.skeleton;
  for (const Joint& j : sk.joints) {
    check_finite(std::vector<double>{j.offset.x, j.offset.y, j.offset.z},
                 "joint " + j.name + "'s OFFSET");
    check_finite(std::vector<double>{j.end_site.x, j.end_site.y, j.end_site.z},
                 "joint " + j.name + "'s End Site");
  }
  const size_t i = first_non_finite(m.values);
  if (i == m.values.size()) return;
  const int width = std::max(sk.channel_count, 1), channel = int(i % size_t(width));
  std::string joint;
  for (const Joint& j : sk.joints)
    if (channel >= j.first_channel && channel < j.first_channel + int(j.channels.size()))
      joint = " (" + j.name + " " + channel_name(j.channels[channel - j.first_channel]) + ")";
  fail("frame " + std::to_string(i / size_t(width)) + ", channel " + std::to_string(channel) +
       joint + " is " + non_finite_name(m.values[i]));
}

Motion parse_bvh(std::string_view text, const std::string& name) {
  return Parser(text, name).parse();
}

Motion read_bvh(const std::filesystem::path& path) {
  return parse_bvh(io::read_file(path), path.string());
}

std::string format_bvh(const Motion& m, int decimals) {
  // What a reader could not read back is not written: more decimals than the buffer holds (or a
  // double has), a value that is NaN or infinite.
  check(decimals <= kMaxBvhDecimals,
        "decimals " + std::to_string(decimals) + ": a BVH is written with 0 to " +
            std::to_string(kMaxBvhDecimals) + " decimals (or every digit, exactly)");
  check_finite_motion(m);
  const Skeleton& sk = m.skeleton;
  std::vector<std::vector<int>> children(sk.size());
  for (int j = 1; j < sk.size(); ++j) children[sk.joints[j].parent].push_back(j);
  std::string s = "HIERARCHY\n";
  auto offset_line = [&](const std::string& indent, const glm::dvec3& o) {
    s += indent + "OFFSET";
    for (int n = 0; n < 3; ++n) {
      s += ' ';
      append_number(s, o[n], decimals);
    }
    s += '\n';
  };
  std::function<void(int, const std::string&)> emit = [&](int j, const std::string& indent) {
    const Joint& joint = sk.joints[j];
    s += indent + (joint.parent < 0 ? "ROOT " : "JOINT ") + joint.name + "\n" + indent + "{\n";
    const std::string in = indent + "\t";
    offset_line(in, joint.offset);
    s += in + "CHANNELS " + std::to_string(joint.channels.size());
    for (Channel c : joint.channels) s += " " + channel_name(c);
    s += '\n';
    for (int c : children[j]) emit(c, in);
    if (joint.has_end_site) {
      s += in + "End Site\n" + in + "{\n";
      offset_line(in + "\t", joint.end_site);
      s += in + "}\n";
    }
    s += indent + "}\n";
  };
  if (sk.size() > 0) emit(0, "");
  s += "MOTION\nFrames: " + std::to_string(m.frames) + "\nFrame Time: ";
  append_number(s, m.frame_time, -1);
  s += '\n';
  s.reserve(s.size() + m.values.size() * size_t(decimals < 0 ? 12 : decimals + 6));
  for (int f = 0; f < m.frames; ++f) {
    const double* row = m.row(f);
    for (int c = 0; c < sk.channel_count; ++c) {
      if (c) s += ' ';
      append_number(s, row[c], decimals);
    }
    s += '\n';
  }
  return s;
}

void write_bvh(const std::filesystem::path& path, const Motion& motion, int decimals) {
  std::string text;
  try {
    text = format_bvh(motion, decimals);
  } catch (const Error& e) {
    fail(path.string() + ": " + e.what());
  }
  io::write_file_atomic(path, text);
}

}  // namespace casg::motion
