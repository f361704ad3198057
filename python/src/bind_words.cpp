// casg.load_words, casg.parse_words and casg.write_textgrid: word timings from TTS engines and
// aligners (io/transcript.hpp), and the TextGrid that makes audio + words + motion a take.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <tuple>
#include <vector>

#include "io/transcript.hpp"
#include "python/src/bindings.hpp"
#include "python/src/errors.hpp"

namespace casg::python {

namespace py = pybind11;

namespace {

using WordTuple = std::tuple<std::string, double, double>;

std::vector<WordTuple> tuples(const std::vector<io::Word>& words) {
  std::vector<WordTuple> out;
  for (const io::Word& w : words) out.emplace_back(w.text, w.start, w.end);
  return out;
}

}  // namespace

void bind_words(py::module_& m) {
  m.def(
      "load_words",
      [](const std::filesystem::path& path) {
        require_exists(path.string());
        return tuples(io::load_transcript(path));
      },
      py::arg("path"),
      "Word timings of a transcript file, any format `casg generate --words` reads (TextGrid, "
      "whisper's JSON, Polly / Azure / edge-tts / ElevenLabs / Google TTS word events, JSON "
      "Lines; .txt: untimed, start = end = -1): [(word, start_s, end_s), ...]");
  m.def(
      "parse_words",
      [](const std::string& json) { return tuples(io::parse_word_json(json, "parse_words")); },
      py::arg("json"),
      "The same from JSON text (or JSON Lines) in memory: [(word, start_s, end_s), ...]");
  m.def(
      "write_textgrid",
      [](const std::filesystem::path& path, const std::vector<WordTuple>& words, double duration) {
        std::vector<io::Word> ws;
        for (const auto& [text, start, end] : words) ws.push_back({text, start, end});
        io::write_textgrid(path, ws, duration);
      },
      py::arg("path"), py::arg("words"), py::arg("duration"),
      "Write [(word, start_s, end_s), ...] as a Praat TextGrid (a \"words\" tier over [0, "
      "duration] s; load_words reads it back exactly). The words must be timed, in order, not "
      "overlapping and within the duration");
}

}  // namespace casg::python
