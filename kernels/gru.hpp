#pragma once
// GRU with PyTorch semantics (torch.nn.GRU, batch_first=False): gates r, z, n in that row order,
//   r = σ(W_ir x + b_ir + W_hr h + b_hr)
//   z = σ(W_iz x + b_iz + W_hz h + b_hz)
//   n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))
//   h' = (1 − z) ⊙ n + z ⊙ h
// stacked over layers (layer l's input is layer l−1's output).
//
// Layouts: sequences are time-major, x [T, B, In] → out [T, B, H]; hidden states [layers, B, H].
//
// Sequence mode (gru_forward) runs, per layer, the input projection of all T steps as one GEMM,
// then per step the recurrent product h·W_hhᵀ (the GEMV path for B <= 8) and one gate kernel,
// all recorded into the context's sequence: L·(2T + 1) dispatches, no host round trip.
// Single-step mode (gru_step) does, per layer, the input GEMV, the recurrent GEMV and the gate
// kernel (updating h in place); it can be recorded once into a caller's sequence and
// re-submitted every frame.
#include <functional>
#include <utility>
#include <vector>

#include "kernels/context.hpp"
#include "kernels/linear.hpp"

namespace casg {

// One layer's parameters as PyTorch stores them (weight_ih_l{k} [3H, in], weight_hh_l{k}
// [3H, H], bias_ih_l{k} [3H], bias_hh_l{k} [3H]); a null bias means zeros.
struct GruLayerParams {
  const float* w_ih = nullptr;
  const float* w_hh = nullptr;
  const float* b_ih = nullptr;
  const float* b_hh = nullptr;
  // Where set, the weight as stored in f16 or q8 (w_ih / w_hh then hold its dequantised values).
  const QuantizedMatrix* q_ih = nullptr;
  const QuantizedMatrix* q_hh = nullptr;
};

struct GruLayer {
  LinearWeights ih;  // W_ih [3H, in] in both layouts, bias b_ih
  LinearWeights hh;  // W_hh [3H, H] in both layouts, no bias (b_hh goes to the gate kernel)
  Tensor b_hh;       // [3H]
  int64_t in = 0;
};

struct GruWeights {
  std::vector<GruLayer> layers;
  int64_t input = 0, hidden = 0;
};

// Packs once at load: layer 0 takes `input` features, later layers `hidden`.
GruWeights pack_gru(Context& ctx, int64_t input, int64_t hidden,
                    const std::vector<GruLayerParams>& layers);

// What backward needs, saved by gru_forward when given (llm.c style: allocate once, reuse).
//   gates[l]   [T, B, 4H]: per step r | z | n | hn, hn = W_hn h + b_hn (before r ⊙)
//   outputs[l] [T, B, H] for l < layers − 1: layer l's hidden states = layer l+1's input
//              (the last layer's are `out`). With these and h0, every h_{t−1} is known.
struct GruActivations {
  std::vector<Tensor> gates, outputs;
  int64_t T = 0, B = 0;
};
GruActivations gru_activations(Context& ctx, const GruWeights& w, int64_t T, int64_t B);

// Sequence mode. x [T, B, In]; h0 [layers, B, H] or empty (zeros); out [T, B, H] (last layer);
// h_n [layers, B, H] (final hidden state per layer) may be null; acts may be null. T ≥ 1.
// Its temporaries (the input projections of all T steps) are fresh per call and held by the
// sequence until it is reset.
void gru_forward(Context& ctx, const GruWeights& w, const Tensor& x, const Tensor& h0, Tensor& out,
                 Tensor* h_n = nullptr, GruActivations* acts = nullptr);

// The shape checks gru_forward and gru_backward share: x [T >= 1, B, In], out [T, B, H] and h0
// [layers, B, H] or empty. Throws casg::Error naming `op`; returns {T, B}.
std::pair<int64_t, int64_t> check_gru_sequence(const char* op, const GruWeights& w, const Tensor& x,
                                               const Tensor& h0, const Tensor& out);

// Single step for autoregressive use: x_t [B, In], h [layers, B, H] updated in place
// (h[layers−1] is the step's output).
// `products` [2, B, 3H] is the step's workspace (W_ih x | W_hh h, from gru_step_products):
// the caller keeps one across the steps of a loop, which a recorded loop would otherwise
// multiply (the sequence holds every buffer it binds).
// acts (gru_activations with T = 1), when given, receives what gru_backward needs of the step,
// as gru_forward's sequence mode saves it (the step's h before it is the backward's h0).
void gru_step(Context& ctx, const GruWeights& w, const Tensor& x_t, Tensor& h, Tensor& products,
              GruActivations* acts = nullptr);
Tensor gru_step_products(Context& ctx, const GruWeights& w, int64_t B);

namespace detail {
// The CPU gate loops (forward and backward): row(b) for the B batch rows of H gates each, on the
// threads when there are enough elements to pay for handing rows out.
void for_gate_rows(int64_t B, int64_t H, const std::function<void(int64_t)>& row);
}  // namespace detail

}  // namespace casg
