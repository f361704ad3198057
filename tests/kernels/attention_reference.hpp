#pragma once
// The attention tests' reference (attention_test, attention_gemm_test, attention_backward_test):
// softmax(q kᵀ / sqrt(dim) + bias, causal mask) v written out plainly, in double.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace casg::test {

using Vec = std::vector<double>;

// attention() in double: q [B, Tq, E], k, v [B, Tk, E], bias [heads, Tq, Tk] or empty.
inline Vec naive_attention(const Vec& q, const Vec& k, const Vec& v, const Vec& bias, int64_t B,
                           int64_t Tq, int64_t Tk, int64_t heads, int64_t E, bool causal) {
  const int64_t dim = E / heads;
  const double scale = 1.0 / std::sqrt(double(dim));
  Vec o(B * Tq * E, 0.0);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t h = 0; h < heads; ++h)
      for (int64_t i = 0; i < Tq; ++i) {
        Vec s(Tk);
        double mx = -1e300;
        for (int64_t j = 0; j < Tk; ++j) {
          double d = 0;
          for (int64_t c = 0; c < dim; ++c)
            d += q[(b * Tq + i) * E + h * dim + c] * k[(b * Tk + j) * E + h * dim + c];
          s[j] = d * scale + (bias.empty() ? 0 : bias[(h * Tq + i) * Tk + j]);
          if (!(causal && j > i)) mx = std::max(mx, s[j]);
        }
        double sum = 0;
        for (int64_t j = 0; j < Tk; ++j) {
          s[j] = (causal && j > i) ? 0 : std::exp(s[j] - mx);
          sum += s[j];
        }
        for (int64_t j = 0; j < Tk; ++j)
          for (int64_t c = 0; c < dim; ++c)
            o[(b * Tq + i) * E + h * dim + c] += s[j] / sum * v[(b * Tk + j) * E + h * dim + c];
      }
  return o;
}

// The same on float inputs, rounded to float: what a kernel's output is compared with.
inline std::vector<float> naive_attention(const std::vector<float>& q, const std::vector<float>& k,
                                          const std::vector<float>& v,
                                          const std::vector<float>& bias, int64_t B, int64_t Tq,
                                          int64_t Tk, int64_t heads, int64_t E, bool causal) {
  const Vec out =
      naive_attention(Vec(q.begin(), q.end()), Vec(k.begin(), k.end()), Vec(v.begin(), v.end()),
                      Vec(bias.begin(), bias.end()), B, Tq, Tk, heads, E, causal);
  return {out.begin(), out.end()};
}

}  // namespace casg::test
