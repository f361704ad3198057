#!/usr/bin/env python3
"""Writes tests/data/model/clip/: a small random CLIP text tower (HF CLIPTextModelWithProjection
layout) with the projected embedding transformers' own CLIPTextModelWithProjection computes.

    /usr/bin/python3 tools/make_clip_fixture.py TRANSFORMERS_SRC   # Debian python3-torch, -numpy

TRANSFORMERS_SRC is the src/ folder of a transformers checkout, run through
tools/hf_transformers.py; the committed goldens came from transformers 4.27.1 as mirrored in
xiaojunjun65/transformers-mlu_4.27.1 at 206a0dd0c172 (see make_wavlm_fixture.py). Weights are
saved twice, as model.safetensors and as pytorch_model.bin, and the C++ test checks both load to
the same result.
"""
import collections
import json
import pathlib
import sys

import numpy as np
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import hf_transformers  # noqa: E402
from make_weight_fixtures import write_safetensors  # noqa: E402

TF = None  # transformers' clip modules, loaded in main()

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "model" / "clip"
CFG = {"architectures": ["CLIPTextModelWithProjection"], "model_type": "clip_text_model",
       "vocab_size": 500, "hidden_size": 32, "intermediate_size": 64, "projection_dim": 24,
       "num_hidden_layers": 2, "num_attention_heads": 4, "max_position_embeddings": 16,
       "hidden_act": "quick_gelu", "layer_norm_eps": 1e-5, "eos_token_id": 2}
IDS = [499, 17, 250, 3, 88, 498, 0, 0]  # argmax (the pool position) is 0: BOS-like max first
IDS2 = [5, 17, 250, 3, 88, 499, 0, 0]   # pool at 5 (EOS-like), zeros after it like clip padding


def weights():
    g = torch.Generator().manual_seed(11)
    W, FF, V, P, E = CFG["hidden_size"], CFG["intermediate_size"], CFG["vocab_size"], \
        CFG["max_position_embeddings"], CFG["projection_dim"]
    r = lambda *s, scale=0.2: torch.randn(*s, generator=g) * scale  # noqa: E731
    t = collections.OrderedDict()
    t["text_model.embeddings.token_embedding.weight"] = r(V, W, scale=0.5)
    t["text_model.embeddings.position_embedding.weight"] = r(P, W, scale=0.1)
    for i in range(CFG["num_hidden_layers"]):
        p = f"text_model.encoder.layers.{i}."
        for n in ("q_proj", "k_proj", "v_proj", "out_proj"):
            t[p + f"self_attn.{n}.weight"] = r(W, W)
            t[p + f"self_attn.{n}.bias"] = r(W, scale=0.05)
        for n in ("layer_norm1", "layer_norm2"):
            t[p + f"{n}.weight"] = 1 + r(W, scale=0.1)
            t[p + f"{n}.bias"] = r(W, scale=0.1)
        t[p + "mlp.fc1.weight"] = r(FF, W)
        t[p + "mlp.fc1.bias"] = r(FF, scale=0.05)
        t[p + "mlp.fc2.weight"] = r(W, FF)
        t[p + "mlp.fc2.bias"] = r(W, scale=0.05)
    t["text_model.final_layer_norm.weight"] = 1 + r(W, scale=0.1)
    t["text_model.final_layer_norm.bias"] = r(W, scale=0.1)
    t["text_projection.weight"] = r(E, W)
    return t


def forward(t, ids):
    """The projected text embedding from transformers' own CLIPTextModelWithProjection (float64).
    eos_token_id 2 selects its legacy pooling, the state at argmax(ids), which 4.27 always uses."""
    cfg = TF.clip.CLIPTextConfig(**{k: v for k, v in CFG.items() if k not in ("architectures", "model_type")})
    model = TF.clip.CLIPTextModelWithProjection(cfg).eval().double()
    missing, unexpected = model.load_state_dict({k: v.double() for k, v in t.items()}, strict=False)
    assert set(missing) <= {"text_model.embeddings.position_ids"} and not unexpected, (missing, unexpected)
    with torch.no_grad():
        return model(input_ids=torch.tensor([ids])).text_embeds[0]


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    global TF
    TF = hf_transformers.load(sys.argv[1], ["clip"])
    OUT.mkdir(parents=True, exist_ok=True)
    t = weights()
    (OUT / "config.json").write_text(json.dumps(CFG, indent=1) + "\n")
    write_safetensors(OUT / "model.safetensors", t)
    torch.save(t, OUT / "pytorch_model.bin")
    expected = {"ids": IDS, "embedding": forward(t, IDS).tolist(),
                "ids2": IDS2, "embedding2": forward(t, IDS2).tolist()}
    (OUT / "expected.json").write_text(json.dumps(expected, indent=1) + "\n")
    print(OUT, np.linalg.norm(expected["embedding"]))


if __name__ == "__main__":
    main()
