#!/usr/bin/env python3
"""Writes tests/data/model/wavlm_base/ and wavlm_large/: two small random WavLM models (the HF
WavLMModel layout) with a short input and every hidden state of transformers' own WavLMModel.

    /usr/bin/python3 tools/make_wavlm_fixture.py TRANSFORMERS_SRC   # Debian python3-torch, -numpy
    /usr/bin/python3 tools/make_wavlm_fixture.py --base-sized DIR

TRANSFORMERS_SRC is the src/ folder of a transformers checkout; tools/hf_transformers.py runs
its modeling_wavlm.py without installing the package. The committed goldens came from
transformers 4.27.1 as mirrored in xiaojunjun65/transformers-mlu_4.27.1 at 206a0dd0c172 (the
v4.27.1 tree with `import torch_mlu` added; huggingface/transformers itself is too large for
our fetch tool); its WavLM classes match huggingface/transformers 008f5c8c29be line for line in
everything a forward runs.

The second form writes only a random model of microsoft/wavlm-base's sizes (config.json,
preprocessor_config.json, model.safetensors, ~380 MB; not committed) for timing the WavLM
branch where the real weights cannot be downloaded (docs/BENCHMARKS.md).

  base  -- feat_extract_norm "group", post-LN layers; positional conv saved as weight_g/weight_v;
           no conv bias; do_normalize false.
  large -- feat_extract_norm "layer", do_stable_layer_norm, conv bias, do_normalize true; the
           positional conv saved as parametrizations.weight.original0/1; fewer buckets so the
           bucket clamp is reached. hidden_states_unnormalized.npy: the same model on the raw
           samples (what casg computes without a preprocessor_config.json).
Weights are saved as model.safetensors and pytorch_model.bin (the C++ tests load both).
"""
import collections
import json
import math
import pathlib
import sys

import numpy as np
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import hf_transformers  # noqa: E402
from make_weight_fixtures import write_safetensors  # noqa: E402

TF = None  # transformers' wavlm modules, loaded in main()

ROOT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "model"
COMMON = {"model_type": "wavlm", "architectures": ["WavLMModel"], "hidden_size": 32,
          "num_hidden_layers": 2, "num_attention_heads": 4, "intermediate_size": 64,
          "hidden_act": "gelu", "feat_extract_activation": "gelu", "conv_dim": [32, 32, 32],
          "conv_kernel": [10, 3, 2], "conv_stride": [5, 2, 2], "num_conv_pos_embeddings": 16,
          "num_conv_pos_embedding_groups": 4, "layer_norm_eps": 1e-5}
VARIANTS = {
    "wavlm_base": dict(COMMON, feat_extract_norm="group", do_stable_layer_norm=False,
                       conv_bias=False, num_buckets=320, max_bucket_distance=800),
    "wavlm_large": dict(COMMON, feat_extract_norm="layer", do_stable_layer_norm=True,
                        conv_bias=True, num_buckets=64, max_bucket_distance=48),
}
SAMPLES = 2000  # 0.125 s at 16 kHz -> 99 frames
# microsoft/wavlm-base's config.json, the fields the C++ loader reads.
BASE_SIZED = {"model_type": "wavlm", "architectures": ["WavLMModel"], "hidden_size": 768,
              "num_hidden_layers": 12, "num_attention_heads": 12, "intermediate_size": 3072,
              "hidden_act": "gelu", "feat_extract_activation": "gelu", "conv_dim": [512] * 7,
              "conv_kernel": [10, 3, 3, 3, 3, 2, 2], "conv_stride": [5, 2, 2, 2, 2, 2, 2],
              "num_conv_pos_embeddings": 128, "num_conv_pos_embedding_groups": 16,
              "layer_norm_eps": 1e-5, "feat_extract_norm": "group", "do_stable_layer_norm": False,
              "conv_bias": False, "num_buckets": 320, "max_bucket_distance": 800}


def weights(cfg, seed):
    g = torch.Generator().manual_seed(seed)
    r = lambda *s, scale=0.3: torch.randn(*s, generator=g) * scale  # noqa: E731
    E, H, FF = cfg["hidden_size"], cfg["num_attention_heads"], cfg["intermediate_size"]
    K, G = cfg["num_conv_pos_embeddings"], cfg["num_conv_pos_embedding_groups"]
    dims, layer_norm = cfg["conv_dim"], cfg["feat_extract_norm"] == "layer"
    t = collections.OrderedDict()
    for i, (c, k) in enumerate(zip(dims, cfg["conv_kernel"])):
        cin = 1 if i == 0 else dims[i - 1]
        p = f"feature_extractor.conv_layers.{i}."
        t[p + "conv.weight"] = r(c, cin, k, scale=1.0 / math.sqrt(cin * k))
        if cfg["conv_bias"]:
            t[p + "conv.bias"] = r(c, scale=0.1)
        if layer_norm or i == 0:
            t[p + "layer_norm.weight"] = 1 + r(c, scale=0.1)
            t[p + "layer_norm.bias"] = r(c, scale=0.1)
    C = dims[-1]
    t["feature_projection.layer_norm.weight"] = 1 + r(C, scale=0.1)
    t["feature_projection.layer_norm.bias"] = r(C, scale=0.1)
    t["feature_projection.projection.weight"] = r(E, C, scale=1.0 / math.sqrt(C))
    t["feature_projection.projection.bias"] = r(E, scale=0.1)
    pos = "encoder.pos_conv_embed.conv."
    g_name, v_name = (pos + "weight_g", pos + "weight_v") if not layer_norm else \
        (pos + "parametrizations.weight.original0", pos + "parametrizations.weight.original1")
    t[g_name] = (0.5 + torch.rand(1, 1, K, generator=g))
    t[v_name] = r(E, E // G, K)
    t[pos + "bias"] = r(E, scale=0.1)
    t["encoder.layer_norm.weight"] = 1 + r(E, scale=0.1)
    t["encoder.layer_norm.bias"] = r(E, scale=0.1)
    for i in range(cfg["num_hidden_layers"]):
        p = f"encoder.layers.{i}."
        for n in ("q_proj", "k_proj", "v_proj", "out_proj"):
            t[p + f"attention.{n}.weight"] = r(E, E, scale=1.0 / math.sqrt(E))
            t[p + f"attention.{n}.bias"] = r(E, scale=0.1)
        t[p + "attention.gru_rel_pos_const"] = 1 + r(1, H, 1, 1, scale=0.3)
        t[p + "attention.gru_rel_pos_linear.weight"] = r(8, E // H, scale=0.5)
        t[p + "attention.gru_rel_pos_linear.bias"] = r(8, scale=0.2)
        if i == 0:
            t[p + "attention.rel_attn_embed.weight"] = r(cfg["num_buckets"], H, scale=1.0)
        for n in ("layer_norm", "final_layer_norm"):
            t[p + f"{n}.weight"] = 1 + r(E, scale=0.1)
            t[p + f"{n}.bias"] = r(E, scale=0.1)
        t[p + "feed_forward.intermediate_dense.weight"] = r(FF, E, scale=1.0 / math.sqrt(E))
        t[p + "feed_forward.intermediate_dense.bias"] = r(FF, scale=0.1)
        t[p + "feed_forward.output_dense.weight"] = r(E, FF, scale=1.0 / math.sqrt(FF))
        t[p + "feed_forward.output_dense.bias"] = r(E, scale=0.1)
    return t, g_name, v_name


def reference(cfg, t, g_name, v_name, samples, normalize):
    """Hidden states of transformers' own WavLMModel (eval mode, float64) for these weights.

    transformers 4.27 stores the positional conv's weight norm as weight_g / weight_v; newer
    releases (torch >= 2.1) as parametrizations.weight.original0/1, the names the large fixture
    is saved under, so both spellings are covered. Normalisation is Wav2Vec2FeatureExtractor's
    zero_mean_unit_var_norm, applied before the model as HF's pipeline does."""
    model = TF.wavlm.WavLMModel(TF.wavlm.WavLMConfig(**cfg)).eval().double()
    state = {k.replace("parametrizations.weight.original0", "weight_g")
              .replace("parametrizations.weight.original1", "weight_v"): v.double()
             for k, v in t.items()}
    missing, unexpected = model.load_state_dict(state, strict=False)
    assert set(missing) <= {"masked_spec_embed"} and not unexpected, (missing, unexpected)
    x = torch.tensor(samples, dtype=torch.float64)[None]
    if normalize:
        x = (x - x.mean()) / torch.sqrt(x.var(unbiased=False) + 1e-7)
    with torch.no_grad():
        hidden = model(x, output_hidden_states=True).hidden_states
    return torch.stack([h[0] for h in hidden]).numpy().astype(np.float32)  # [layers + 1, T, E]


def save_npy(path, a):
    np.save(path, np.ascontiguousarray(a, dtype=np.float32))


def write_config(out, cfg):
    (out / "config.json").write_text(json.dumps(cfg, indent=1) + "\n")
    (out / "preprocessor_config.json").write_text(json.dumps(
        {"feature_extractor_type": "Wav2Vec2FeatureExtractor", "sampling_rate": 16000,
         "do_normalize": cfg["do_stable_layer_norm"], "return_attention_mask": True},
        indent=1) + "\n")


def write_base_sized(out):
    out.mkdir(parents=True, exist_ok=True)
    t, _, _ = weights(BASE_SIZED, 7)
    write_config(out, BASE_SIZED)
    write_safetensors(out / "model.safetensors", t)
    print(out, sum(v.numel() for v in t.values()), "parameters")


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--base-sized":
        write_base_sized(pathlib.Path(sys.argv[2]))
        return
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    global TF
    TF = hf_transformers.load(sys.argv[1], ["wavlm"])
    rng = np.random.default_rng(5)
    n = np.arange(SAMPLES)
    audio = (0.3 * np.sin(2 * np.pi * 230 * n / 16000) + 0.05 * rng.standard_normal(SAMPLES) +
             0.2).astype(np.float32)  # an offset, so the large model's normalisation matters
    for seed, (name, cfg) in enumerate(VARIANTS.items()):
        out = ROOT / name
        out.mkdir(parents=True, exist_ok=True)
        t, g_name, v_name = weights(cfg, 21 + seed)
        write_config(out, cfg)
        write_safetensors(out / "model.safetensors", t)
        torch.save(t, out / "pytorch_model.bin")
        save_npy(out / "input.npy", audio)
        normalize = cfg["do_stable_layer_norm"]  # as write_config's do_normalize
        hidden = reference(cfg, t, g_name, v_name, audio.astype(np.float64), normalize)
        save_npy(out / "hidden_states.npy", hidden)
        if normalize:  # the same model given the samples as they are (no preprocessor config)
            save_npy(out / "hidden_states_unnormalized.npy",
                     reference(cfg, t, g_name, v_name, audio.astype(np.float64), False))
        print(out, hidden.shape, float(np.abs(hidden).mean()))


if __name__ == "__main__":
    main()
