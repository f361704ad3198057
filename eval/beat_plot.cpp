#include "eval/beat_plot.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "audio/onsets.hpp"
#include "core/error.hpp"
#include "eval/beat_align.hpp"
#include "eval/controls.hpp"
#include "eval/joints.hpp"

namespace casg::eval {

namespace {

constexpr int kLeft = 60, kRight = 16, kTop = 24, kBottom = 22, kPanel = 170;
const motion::Rgb kAxis{60, 60, 60}, kOnset{220, 60, 40},
    kLine[2] = {{40, 100, 200}, {20, 150, 90}};

std::string upper(std::string s) {
  for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// The file's name without its folders, in the characters the bitmap font has.
std::string file_label(const std::string& path) {
  std::string s = path.substr(path.find_last_of('/') + 1);
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-') c = ' ';
  return s;
}

struct Panel {
  std::string title;
  std::vector<std::vector<double>> curves;  // per curve, one value per frame
  std::vector<std::vector<int>> beats;      // per curve, frames
  std::vector<std::string> names;
  double rate = 30;  // curve samples per second
};

void draw(motion::Image& img, int y0, const Panel& p, double seconds,
          const std::vector<double>& onsets) {
  const int w = img.width();
  const auto X = [&](double s) { return float(kLeft + s / seconds * (w - kLeft - kRight)); };
  double top = 1e-9;
  for (const auto& c : p.curves)
    for (double v : c) top = std::max(top, v);
  const auto Y = [&](double v) {
    return float(y0 + kPanel - kBottom - v / top * (kPanel - kTop - kBottom));
  };
  for (double s : onsets)
    img.segment(X(s), float(y0 + kTop), X(s), float(y0 + kPanel - kBottom), 0.5f, kOnset, 0.45f);
  for (size_t c = 0; c < p.curves.size(); ++c) {
    const auto& v = p.curves[c];
    for (size_t t = 1; t < v.size(); ++t)
      img.segment(X((t - 1) / p.rate), Y(v[t - 1]), X(t / p.rate), Y(v[t]), 0.7f, kLine[c % 2]);
    if (c < p.beats.size())
      for (int b : p.beats[c]) img.disk(X(b / p.rate), Y(v[size_t(b)]), 3.0f, kLine[c % 2]);
  }
  img.segment(float(kLeft), float(y0 + kPanel - kBottom), float(w - kRight),
              float(y0 + kPanel - kBottom), 0.8f, kAxis);
  int x = kLeft + img.text(kLeft, y0 + 4, upper(p.title), kAxis, 2) + 24;
  for (size_t c = 0; c < p.names.size(); ++c) {
    img.segment(float(x), float(y0 + 11), float(x + 18), float(y0 + 11), 1.5f, kLine[c % 2]);
    x += 24 + img.text(x + 24, y0 + 4, upper(p.names[c]), kAxis, 2) + 16;
  }
}

}  // namespace

motion::Image plot_beats(const ClipInput& clip, const EvalOptions& o,
                         const std::vector<std::string>& joints, int width) {
  const EmageOptions eo;
  const size_t a0 = size_t(std::lround(clip.start * kBeatAudioRate));
  const size_t a1 = std::min(clip.audio.size(), size_t(std::lround(clip.end * kBeatAudioRate)));
  const std::vector<float> audio(clip.audio.begin() + long(a0), clip.audio.begin() + long(a1));

  std::vector<const motion::Motion*> whole{&clip.motion};
  std::vector<std::string> titles{"generated " + file_label(clip.motion_path)};
  if (clip.reference) {
    whole.push_back(&*clip.reference);
    titles.push_back("reference " + file_label(clip.reference_path));
  }
  std::vector<Panel> panels;
  std::vector<double> onsets;
  double seconds = 0;
  for (size_t k = 0; k < whole.size(); ++k) {
    const auto [first, end] = segment_frames(clip, *whole[k]);
    const motion::Motion part = cut_frames(*whole[k], first, end);
    const std::vector<int> scored = find_joints(part.skeleton, o.joints, titles[k]);
    std::vector<std::string> names = joints;
    if (names.empty())
      for (size_t i = scored.size() >= 2 ? scored.size() - 2 : 0; i < scored.size(); ++i)
        names.push_back(part.skeleton.joints[size_t(scored[i])].name);
    check(names.size() == 2, "--plot-joints: name two joints");
    std::vector<int> pick;
    for (const auto& n : names) {
      const auto it = std::find_if(scored.begin(), scored.end(), [&](int j) {
        return part.skeleton.joints[size_t(j)].name == n;
      });
      check(it != scored.end(), "--plot-joints: '" + n + "' is not among the scored joints");
      pick.push_back(int(it - scored.begin()));
    }
    const motion::Motion& norm_source = clip.reference ? *clip.reference : *whole[k];
    const std::vector<double> mean_speed = mean_joint_speeds(
        track_of(norm_source), find_joints(norm_source.skeleton, o.joints, titles.back()));
    onsets = emage_onsets(audio, part.frames, part.fps(), eo);
    const Track t = track_of(part);
    const EmageScore score = emage_beat_align(t, scored, mean_speed, onsets, eo);
    const auto speed = joint_speeds(t, scored);
    Panel p{
        titles[k] + " - speed / mean speed and the beats emage keeps", {}, {}, names, part.fps()};
    for (int i : pick) {
      std::vector<double> curve;
      for (int f = eo.mask; f < part.frames - eo.mask; ++f)
        curve.push_back(
            mean_speed[size_t(i)] > 0 ? speed[size_t(f)][size_t(i)] / mean_speed[size_t(i)] : 0.0);
      p.curves.push_back(std::move(curve));
      p.beats.push_back(score.beats[size_t(i)]);
    }
    seconds = std::max(seconds, (part.frames - 2 * eo.mask) / part.fps());
    panels.push_back(std::move(p));
  }
  // The onset strength over the scored window, one value per 512-sample hop.
  const auto [first, end] = segment_frames(clip, clip.motion);
  const std::vector<float> env =
      emage_onset_strength(emage_audio_slice(audio, end - first, clip.motion.fps(), eo));
  Panel audio_panel{"audio onset strength and onsets - emage detector",
                    {std::vector<double>(env.begin(), env.end())},
                    {},
                    {},
                    double(kBeatAudioRate) / 512};
  motion::Image img(width, kPanel * int(panels.size() + 1) + 30, {255, 255, 255});
  draw(img, 0, audio_panel, seconds, onsets);
  for (size_t k = 0; k < panels.size(); ++k)
    draw(img, kPanel * int(k + 1), panels[k], seconds, onsets);
  // Ticks in seconds of the clip: the scored window starts mask frames after the segment.
  const double offset = clip.start + eo.mask / clip.motion.fps();
  const int step = std::max(1, int(seconds / 12)), y = kPanel * int(panels.size() + 1) + 6;
  img.text(4, y, "S", kAxis, 2);
  for (int s = int(std::ceil(offset)); s <= int(offset + seconds); s += step) {
    const std::string label = std::to_string(s);
    const float x = float(kLeft + (s - offset) / seconds * (width - kLeft - kRight));
    img.text(int(x) - motion::Image::text_width(label) / 2, y, label, kAxis, 2);
  }
  return img;
}

}  // namespace casg::eval
