#pragma once
// The GRU tests' reference: the PyTorch equations written out plainly, accumulating in double.
// The forward test runs it in float against the kernels; the backward test runs it in double under
// finite differences.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "kernels/gru.hpp"

namespace casg::test {

struct GruCase {
  int64_t T, B, In, H, L;
};

// PyTorch-layout parameters of an L-layer GRU.
template <typename V>
struct GruParams {
  std::vector<std::vector<V>> w_ih, w_hh, b_ih, b_hh;
};

inline std::vector<GruLayerParams> gru_views(const GruParams<float>& p) {
  std::vector<GruLayerParams> v;
  for (size_t l = 0; l < p.w_ih.size(); ++l)
    v.push_back({p.w_ih[l].data(), p.w_hh[l].data(), p.b_ih[l].data(), p.b_hh[l].data()});
  return v;
}

// Returns out [T,B,H]; fills h_n [L,B,H] and gates[l] [T,B,4H] (r, z, n, W_hn h + b_hn) unless
// null.
template <typename V>
std::vector<V> naive_gru(const GruCase& c, const GruParams<V>& p, const std::vector<V>& x,
                         const std::vector<V>& h0, std::type_identity_t<std::vector<V>>* h_n,
                         std::type_identity_t<std::vector<std::vector<V>>>* gates) {
  const int64_t T = c.T, B = c.B, H = c.H;
  std::vector<V> seq = x;
  if (h_n) h_n->assign(c.L * B * H, V(0));
  if (gates) gates->assign(c.L, std::vector<V>(T * B * 4 * H));
  for (int64_t l = 0; l < c.L; ++l) {
    const int64_t in = l == 0 ? c.In : H;
    std::vector<V> h(B * H), next(T * B * H);
    if (!h0.empty()) std::copy(h0.begin() + l * B * H, h0.begin() + (l + 1) * B * H, h.begin());
    for (int64_t t = 0; t < T; ++t) {
      std::vector<V> hnew(B * H);
      for (int64_t b = 0; b < B; ++b)
        for (int64_t j = 0; j < H; ++j) {
          double gi[3], gh[3];
          for (int g = 0; g < 3; ++g) {
            const int64_t row = g * H + j;
            double si = p.b_ih[l][row], sh = p.b_hh[l][row];
            for (int64_t k = 0; k < in; ++k)
              si += double(p.w_ih[l][row * in + k]) * seq[(t * B + b) * in + k];
            for (int64_t k = 0; k < H; ++k) sh += double(p.w_hh[l][row * H + k]) * h[b * H + k];
            gi[g] = si;
            gh[g] = sh;
          }
          const double r = 1 / (1 + std::exp(-(gi[0] + gh[0])));
          const double z = 1 / (1 + std::exp(-(gi[1] + gh[1])));
          const double n = std::tanh(gi[2] + r * gh[2]);
          hnew[b * H + j] = V((1 - z) * n + z * h[b * H + j]);
          if (gates) {
            V* a = (*gates)[l].data() + (t * B + b) * 4 * H + j;
            a[0] = V(r);
            a[H] = V(z);
            a[2 * H] = V(n);
            a[3 * H] = V(gh[2]);
          }
        }
      h = hnew;
      std::copy(h.begin(), h.end(), next.begin() + t * B * H);
    }
    if (h_n) std::copy(h.begin(), h.end(), h_n->begin() + l * B * H);
    seq = next;
  }
  return seq;
}

}  // namespace casg::test
