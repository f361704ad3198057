#!/usr/bin/env python3
"""The expected ids for tests/data/text/clip_cases.json from openai/CLIP's own tokenizer
(clip/simple_tokenizer.py, with the real ftfy).

    /usr/bin/python3 tools/clip_tokenizer_reference.py CLIP_REPO FTFY_REPO [bpe_simple_vocab_16e6.txt.gz]

CLIP_REPO: a checkout of openai/CLIP (committed cases: d05afc436d78f1c48dc0dbf8e5980a9d471f35f6);
FTFY_REPO: a checkout of rspeer/python-ftfy, which Debian does not package (committed cases:
6.3.1, 74dd0452b48286a3770013b3a02755313bd5575e). Needs Debian's python3-regex and
python3-wcwidth. The vocabulary defaults to the repository's data/clip copy.
"""
import importlib.util
import json
import pathlib
import sys


ROOT = pathlib.Path(__file__).resolve().parent.parent
DEFAULT_VOCAB = ROOT / "data" / "clip" / "bpe_simple_vocab_16e6.txt.gz"


def tokenize(tok, text, context=77):
    """clip.tokenize(text, truncate=True) (openai/CLIP clip/clip.py), without the zero padding;
    clip.py itself imports torchvision and PIL, so its four lines are repeated here."""
    sot, eot = tok.encoder["<|startoftext|>"], tok.encoder["<|endoftext|>"]
    ids = [sot] + tok.encode(text) + [eot]
    if len(ids) > context:
        ids = ids[:context]
        ids[-1] = eot
    return ids


CASES = [
    "a photo of a cat",
    "It's what they'll do, isn't it? I'd've known we're here & you've been there; I'm sure.",
    "In 2024 there were 1,234,567 people: 3.14% of 42, room 101b.",
    "Wait!!! What?!... (really) -- yes;;; #hashtag @user <html> ~~~",
    "MiXeD CaSe WoRdS and ALLCAPS SHOUTING",
    "   extra   \t whitespace \n\n everywhere   ",
    "Café naïve résumé Zürich façade São Paulo Ærøskøbing",
    "I love pizza 🍕🍕 and 😀 smiles ❤️ 👍🏽",
    "don’t “quote” me &amp; &lt;tag&gt; &#39;ok&#39; ＦＵＬＬ ﬁne",
    "你好世界 こんにちは Привет мир İstanbul ²½",
    "",
    "So the first thing I like to do every single morning, before anything else happens, is to "
    "go outside for a long walk around the lake near my house, and then I come back, make some "
    "really strong coffee, sit down at the kitchen table and read the news for about an hour or "
    "so while the sun comes up over the trees, and after that, when the cups are empty and the "
    "birds have gone quiet again, I finally open the laptop and start to work on whatever is due.",
]


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    clip_repo, ftfy_repo = sys.argv[1], sys.argv[2]
    vocab = sys.argv[3] if len(sys.argv) > 3 else DEFAULT_VOCAB
    sys.path.insert(0, ftfy_repo)
    spec = importlib.util.spec_from_file_location(
        "simple_tokenizer", pathlib.Path(clip_repo) / "clip" / "simple_tokenizer.py")
    simple_tokenizer = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(simple_tokenizer)
    tok = simple_tokenizer.SimpleTokenizer(str(vocab))
    cases = [{"text": t, "encoded": tok.encode(t), "tokens": tokenize(tok, t)} for t in CASES]
    assert len(cases[-1]["encoded"]) > 77
    out = ROOT / "tests" / "data" / "text" / "clip_cases.json"
    out.write_text(json.dumps(cases, ensure_ascii=False, indent=1) + "\n")


if __name__ == "__main__":
    main()
