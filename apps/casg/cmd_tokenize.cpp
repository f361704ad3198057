// casg tokenize: CLIP BPE token ids of a text, as the CLIP text tower reads them.
#include <cstdio>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "text/clip_tokenizer.hpp"

namespace casg::cli {

void add_tokenize_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("tokenize", "CLIP token ids (BOS ... EOS, at most 77) of a text");
  static std::string model, vocab, text;
  static size_t context = 77;
  static bool pad = false;
  cmd->add_option("-m,--model", model, "Hugging Face CLIP directory (vocab.json + merges.txt)");
  cmd->add_option("--vocab", vocab, "Original bpe_simple_vocab_16e6.txt.gz");
  cmd->add_option("--text", text, "Text to tokenize")->required();
  cmd->add_option("--context", context, "Context length (longer text is cut, EOS kept last)")
      ->check(in_range(2, 4096))
      ->capture_default_str();
  cmd->add_flag("--pad", pad, "Pad with 0 to the context length, as clip.tokenize does");
  cmd->callback([] {
    check(model.empty() != vocab.empty(),
          "tokenize: give exactly one of --model DIR or --vocab FILE");
    const auto tok = text::ClipTokenizer::load(model.empty() ? vocab : model);
    std::string line;
    for (int32_t id : tok.tokenize(text, context, pad))
      line += (line.empty() ? "" : " ") + std::to_string(id);
    std::puts(line.c_str());
  });
}

}  // namespace casg::cli
