#pragma once
// GRU backward through time (BPTT over the whole window) for gru_forward's sequence mode, from
// the activations it saved (GruActivations: r | z | n | hn per step, inner layers' outputs).
//
// Per layer, top down, per step t = T−1 … 0 (dH = dout_t + carried dh):
//   one gate-backward kernel (shaders/gru_backward.comp):
//     dn = dH (1 − z), dz = dH (h − n), da_n = dn (1 − n²), da_r = da_n hn r (1 − r),
//     da_z = dz z (1 − z);  d(xp) = [da_r, da_z, da_n], d(gh) = [da_r, da_z, r da_n] (gh = W_hh h
//     + b_hh; the r ⊙ hn path), dh_prev = dH z
//   then dh_prev += d(gh) · W_hh (a GEMM/GEMV);
// after the loop, two big GEMMs over all T·B rows: dW_ih += d(xp)ᵀ x, dW_hh += d(gh)ᵀ h_prev,
// db_ih += Σ d(xp), db_hh += Σ d(gh), and the layer's input gradient d(xp) · W_ih (which is the
// next layer down's dout). L·(2T + 6) dispatches, all recorded into the context's sequence.
#include <vector>

#include "kernels/context.hpp"
#include "kernels/gru.hpp"

namespace casg {

// Weight gradients in PyTorch layouts, accumulated into (+=) by gru_backward.
struct GruLayerGrads {
  Tensor w_ih;  // [3H, in]
  Tensor w_hh;  // [3H, H]
  Tensor b_ih;  // [3H]
  Tensor b_hh;  // [3H]
};
struct GruGrads {
  std::vector<GruLayerGrads> layers;
};
GruGrads gru_grads(Context& ctx, const GruWeights& w);  // zero-filled

// x [T, B, In], h0 [L, B, H] or empty (zeros), acts and out as gru_forward wrote them, dout
// [T, B, H] (the last layer's outputs' gradient); dh_n [L, B, H] or null (the final states'
// gradient). dx [T, B, In] and dh0 [L, B, H] are overwritten; either may be null.
// Its temporaries are held by the sequence until it is reset (Context::run()).
void gru_backward(Context& ctx, const GruWeights& w, const Tensor& x, const Tensor& h0,
                  const GruActivations& acts, const Tensor& out, const Tensor& dout,
                  const Tensor* dh_n, Tensor* dx, Tensor* dh0, GruGrads& grads);

}  // namespace casg
