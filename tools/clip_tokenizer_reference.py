#!/usr/bin/env python3
"""Reference CLIP tokenizer following openai/CLIP simple_tokenizer.py, and the expected ids for
tests/data/text/clip_cases.json.

    /usr/bin/python3 tools/clip_tokenizer_reference.py [path/to/bpe_simple_vocab_16e6.txt.gz]

Uses Debian's python3-regex for the original \\p{L}/\\p{N} pattern. ftfy is not packaged by
Debian, so fix_text below applies the same subset of ftfy.fix_text as the C++ (quotes,
ligatures, full-width ASCII, control characters); everything else is as in the original.
"""
import gzip
import html
import json
import pathlib
import re
import sys

import regex

ROOT = pathlib.Path(__file__).resolve().parent.parent
DEFAULT_VOCAB = ROOT / "data" / "clip" / "bpe_simple_vocab_16e6.txt.gz"


def bytes_to_unicode():
    bs = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + \
        list(range(ord("®"), ord("ÿ") + 1))
    cs = bs[:]
    n = 0
    for b in range(256):
        if b not in bs:
            bs.append(b)
            cs.append(256 + n)
            n += 1
    return dict(zip(bs, [chr(c) for c in cs]))


def get_pairs(word):
    return {(word[i], word[i + 1]) for i in range(len(word) - 1)}


LIGATURES = {"\ufb00": "ff", "\ufb01": "fi", "\ufb02": "fl", "\ufb03": "ffi", "\ufb04": "ffl",
             "\ufb05": "\u017ft", "\ufb06": "st", "\u0132": "IJ", "\u0133": "ij"}


def fix_text(text):
    text = re.sub("[\u02bc\u2018-\u201b]", "'", text)
    text = re.sub("[\u201c-\u201f]", '"', text)
    text = "".join(chr(ord(c) - 0xff01 + 0x21) if 0xff01 <= ord(c) <= 0xff5e else c for c in text)
    text = text.replace("\u3000", " ")
    text = "".join(LIGATURES.get(c, c) for c in text)
    return re.sub("[\x00-\x08\x0b\x0e-\x1f\x7f\ufeff]", "", text)


class SimpleTokenizer:
    def __init__(self, bpe_path):
        self.byte_encoder = bytes_to_unicode()
        merges = gzip.open(bpe_path).read().decode("utf-8").split("\n")
        merges = [tuple(m.split()) for m in merges[1:49152 - 256 - 2 + 1]]
        vocab = list(self.byte_encoder.values())
        vocab = vocab + [v + "</w>" for v in vocab]
        vocab += ["".join(m) for m in merges] + ["<|startoftext|>", "<|endoftext|>"]
        self.encoder = dict(zip(vocab, range(len(vocab))))
        self.bpe_ranks = dict(zip(merges, range(len(merges))))
        self.pat = regex.compile(r"""<\|startoftext\|>|<\|endoftext\|>|'s|'t|'re|'ve|'m|'ll|'d|[\p{L}]+|[\p{N}]|[^\s\p{L}\p{N}]+""", regex.IGNORECASE)

    def bpe(self, token):
        if token in ("<|startoftext|>", "<|endoftext|>"):
            return token
        word = tuple(token[:-1]) + (token[-1] + "</w>",)
        pairs = get_pairs(word)
        if not pairs:
            return token + "</w>"
        while True:
            bigram = min(pairs, key=lambda p: self.bpe_ranks.get(p, float("inf")))
            if bigram not in self.bpe_ranks:
                break
            first, second = bigram
            new_word, i = [], 0
            while i < len(word):
                try:
                    j = word.index(first, i)
                    new_word.extend(word[i:j])
                    i = j
                except ValueError:
                    new_word.extend(word[i:])
                    break
                if word[i] == first and i < len(word) - 1 and word[i + 1] == second:
                    new_word.append(first + second)
                    i += 2
                else:
                    new_word.append(word[i])
                    i += 1
            word = tuple(new_word)
            if len(word) == 1:
                break
            pairs = get_pairs(word)
        return " ".join(word)

    def encode(self, text):
        text = html.unescape(html.unescape(fix_text(text))).strip()
        text = re.sub(r"\s+", " ", text).strip().lower()
        ids = []
        for token in regex.findall(self.pat, text):
            if token not in ("<|startoftext|>", "<|endoftext|>"):
                token = "".join(self.byte_encoder[b] for b in token.encode("utf-8"))
            ids.extend(self.encoder[t] for t in self.bpe(token).split(" "))
        return ids

    def tokenize(self, text, context=77):
        """clip.tokenize(text, truncate=True), without the zero padding."""
        ids = [self.encoder["<|startoftext|>"]] + self.encode(text) + [self.encoder["<|endoftext|>"]]
        if len(ids) > context:
            ids = ids[:context]
            ids[-1] = self.encoder["<|endoftext|>"]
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
    vocab = sys.argv[1] if len(sys.argv) > 1 else DEFAULT_VOCAB
    tok = SimpleTokenizer(vocab)
    cases = [{"text": t, "encoded": tok.encode(t), "tokens": tok.tokenize(t)} for t in CASES]
    assert len(cases[-1]["encoded"]) > 77
    out = ROOT / "tests" / "data" / "text" / "clip_cases.json"
    out.write_text(json.dumps(cases, ensure_ascii=False, indent=1) + "\n")


if __name__ == "__main__":
    main()
