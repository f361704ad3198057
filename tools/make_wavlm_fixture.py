#!/usr/bin/env python3
"""Writes tests/data/model/wavlm_base/ and wavlm_large/: two small random WavLM models (the HF
WavLMModel layout) with a short input and every expected hidden state.

    /usr/bin/python3 tools/make_wavlm_fixture.py      # Debian python3-torch, python3-numpy
    /usr/bin/python3 tools/make_wavlm_fixture.py --base-sized DIR

The second form writes only a random model of microsoft/wavlm-base's sizes (config.json,
preprocessor_config.json, model.safetensors, ~380 MB; not committed) for timing the WavLM
branch where the real weights cannot be downloaded (docs/BENCHMARKS.md).

The reference forward below follows HF transformers' modeling_wavlm.py with plain torch ops in
float64 (transformers is not needed):
  base  -- feat_extract_norm "group" (GroupNorm on conv layer 0), post-LN layers after the
           encoder LayerNorm; positional conv stored as weight_g / weight_v; no conv bias.
  large -- feat_extract_norm "layer" (LayerNorm in every conv layer), do_stable_layer_norm
           (pre-LN layers, final LayerNorm); positional conv stored as
           parametrizations.weight.original0/1; conv bias; normalised input; fewer buckets so
           the bucket clamp is reached.
The effective positional conv weight comes from torch._weight_norm(v, g, dim=2), the same call
nn.utils.weight_norm makes, and the attention is checked against F.multi_head_attention_forward.
Weights are saved as model.safetensors and pytorch_model.bin (the C++ tests load both).
"""
import collections
import json
import math
import pathlib
import sys

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from make_weight_fixtures import write_safetensors  # noqa: E402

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


def bucket(rel, num_buckets, max_distance):
    """HF WavLMAttention._relative_positions_bucket (float32 log, as torch computes it)."""
    nb = num_buckets // 2
    buckets = (rel > 0).to(torch.long) * nb
    rel = torch.abs(rel)
    max_exact = nb // 2
    is_small = rel < max_exact
    large = torch.log(rel.float() / max_exact) / math.log(max_distance / max_exact) * (nb - max_exact)
    large = torch.min((max_exact + large).to(torch.long), torch.full_like(rel, nb - 1))
    return buckets + torch.where(is_small, rel, large)


def attention(d, p, x, pos_bias, cfg):
    """WavLMAttention.forward for batch 1: x [T, E], pos_bias [H, T, T] -> [T, E]."""
    T, E = x.shape
    H = cfg["num_attention_heads"]
    hd = E // H
    gx = x.view(T, H, hd).permute(1, 0, 2)                                   # [H, T, hd]
    proj = gx @ d[p + "gru_rel_pos_linear.weight"].T + d[p + "gru_rel_pos_linear.bias"]
    proj = proj.view(H, T, 2, 4).sum(-1)
    gate_a, gate_b = torch.sigmoid(proj).chunk(2, dim=-1)                    # [H, T, 1]
    gate = gate_a * (gate_b * d[p + "gru_rel_pos_const"].view(H, 1, 1) - 1.0) + 2.0
    bias = gate * pos_bias                                                   # [H, T, T]
    lin = lambda n: x @ d[p + n + ".weight"].T + d[p + n + ".bias"]  # noqa: E731
    q, k, v = (lin(n).view(T, H, hd).transpose(0, 1) for n in ("q_proj", "k_proj", "v_proj"))
    a = torch.softmax(q @ k.transpose(1, 2) * hd ** -0.5 + bias, dim=-1) @ v
    out = a.transpose(0, 1).reshape(T, E) @ d[p + "out_proj.weight"].T + d[p + "out_proj.bias"]
    ref, _ = F.multi_head_attention_forward(
        x[:, None], x[:, None], x[:, None], E, H, torch.empty([0]),
        torch.cat([d[p + n + ".bias"] for n in ("q_proj", "k_proj", "v_proj")]), None, None,
        False, 0.0, d[p + "out_proj.weight"], d[p + "out_proj.bias"], False, None, False, bias,
        use_separate_proj_weight=True, q_proj_weight=d[p + "q_proj.weight"],
        k_proj_weight=d[p + "k_proj.weight"], v_proj_weight=d[p + "v_proj.weight"])
    assert torch.allclose(out, ref[:, 0], atol=1e-10), "attention differs from torch's"
    return out


def forward(t, cfg, g_name, v_name, samples):
    d = {k: v.double() for k, v in t.items()}
    E, eps = cfg["hidden_size"], cfg["layer_norm_eps"]
    stable, layer_norm = cfg["do_stable_layer_norm"], cfg["feat_extract_norm"] == "layer"
    ln = lambda x, n, e=eps: F.layer_norm(x, x.shape[-1:], d[n + ".weight"], d[n + ".bias"], e)  # noqa
    lin = lambda x, n: x @ d[n + ".weight"].T + d[n + ".bias"]  # noqa: E731
    x = torch.tensor(samples, dtype=torch.float64)
    if stable:  # Wav2Vec2FeatureExtractor(do_normalize=True)
        x = (x - x.mean()) / torch.sqrt(x.var(unbiased=False) + 1e-7)
    h = x[None, None]
    for i, s in enumerate(cfg["conv_stride"]):
        p = f"feature_extractor.conv_layers.{i}."
        h = F.conv1d(h, d[p + "conv.weight"], d.get(p + "conv.bias"), stride=s)
        if layer_norm:
            h = ln(h.transpose(1, 2), p + "layer_norm", 1e-5).transpose(1, 2)
        elif i == 0:
            h = F.group_norm(h, h.shape[1], d[p + "layer_norm.weight"], d[p + "layer_norm.bias"], 1e-5)
        h = F.gelu(h)
    h = lin(ln(h[0].T, "feature_projection.layer_norm"), "feature_projection.projection")  # [T, E]
    T = h.shape[0]
    w = torch._weight_norm(d[v_name], d[g_name], 2)
    K = cfg["num_conv_pos_embeddings"]
    pc = F.conv1d(h.T[None], w, d["encoder.pos_conv_embed.conv.bias"], padding=K // 2,
                  groups=cfg["num_conv_pos_embedding_groups"])
    if K % 2 == 0:
        pc = pc[:, :, :-1]
    h = h + F.gelu(pc)[0].T
    if not stable:
        h = ln(h, "encoder.layer_norm")
    ctx = torch.arange(T)[:, None]
    mem = torch.arange(T)[None, :]
    emb = d["encoder.layers.0.attention.rel_attn_embed.weight"]
    pos_bias = emb[bucket(mem - ctx, cfg["num_buckets"], cfg["max_bucket_distance"])].permute(2, 0, 1)
    hidden = []
    for i in range(cfg["num_hidden_layers"]):
        hidden.append(h)
        p = f"encoder.layers.{i}."
        ff = lambda y: lin(F.gelu(lin(y, p + "feed_forward.intermediate_dense")),  # noqa: E731
                           p + "feed_forward.output_dense")
        if stable:
            h = h + attention(d, p + "attention.", ln(h, p + "layer_norm"), pos_bias, cfg)
            h = h + ff(ln(h, p + "final_layer_norm"))
        else:
            h = ln(h + attention(d, p + "attention.", h, pos_bias, cfg), p + "layer_norm")
            h = ln(h + ff(h), p + "final_layer_norm")
    hidden.append(ln(h, "encoder.layer_norm") if stable else h)
    return torch.stack(hidden).numpy().astype(np.float32)  # [layers + 1, T, E]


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
        hidden = forward(t, cfg, g_name, v_name, audio.astype(np.float64))
        save_npy(out / "hidden_states.npy", hidden)
        print(out, hidden.shape, float(np.abs(hidden).mean()))


if __name__ == "__main__":
    main()
