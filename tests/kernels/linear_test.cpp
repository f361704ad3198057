// Linear layers (kernels/linear.hpp): both backends against each other over the GEMV and GEMM
// paths, and the backward against central differences in double.
#include "kernels/linear.hpp"

#include <string>
#include <tuple>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

TEST(Linear, ForwardAndBackwardMatchCpu) {
  for (auto [M, in, out] : {std::tuple{1, 5, 3}, std::tuple{17, 33, 65}, std::tuple{40, 64, 8}}) {
    auto w = test::random_vector(out * in, 11), b = test::random_vector(out, 12);
    auto x = test::random_vector(M * in, 13), dy = test::random_vector(M * out, 14);
    std::vector<std::vector<float>> results[2];
    for (int backend = 0; backend < 2; ++backend) {
      Context ctx = backend ? Context::vulkan() : Context::cpu();
      LinearWeights lw = pack_linear(ctx, w.data(), b.data(), out, in);
      Tensor tx = ctx.from({M, in}, x), tdy = ctx.from({M, out}, dy);
      Tensor y = ctx.zeros({M, out}), dx = ctx.zeros({M, in});
      Tensor dw = ctx.zeros({in, out}), db = ctx.zeros({out});
      linear_forward(ctx, tx, lw, y, Activation::elu);
      linear_backward(ctx, tdy, tx, lw, &dx, &dw, &db);
      results[backend] = {ctx.read(y), ctx.read(dx), ctx.read(dw), ctx.read(db)};
    }
    for (int i = 0; i < 4; ++i) test::expect_close(results[1][i], results[0][i], 1e-4, "linear");
  }
}

// Σ dy · (x·Wᵀ + b) differentiated by central differences in double, for x, W and b: what
// linear_backward returns as dx, dw_t (transposed, added to what it held) and db (added to).
TEST(Linear, BackwardMatchesFiniteDifferences) {
  for (auto [M, in, out] :
       {std::tuple<int64_t, int64_t, int64_t>{1, 1, 1}, {3, 7, 5}, {9, 13, 2}}) {
    SCOPED_TRACE(std::to_string(M) + "x" + std::to_string(in) + "->" + std::to_string(out));
    const auto w = test::random_vector(size_t(out * in), 21),
               b = test::random_vector(size_t(out), 22);
    const auto x = test::random_vector(size_t(M * in), 23),
               dy = test::random_vector(size_t(M * out), 24);
    std::vector<double> xd(x.begin(), x.end()), wd(w.begin(), w.end()), bd(b.begin(), b.end());
    const auto loss = [&] {
      double s = 0;
      for (int64_t m = 0; m < M; ++m)
        for (int64_t o = 0; o < out; ++o) {
          double y = bd[size_t(o)];
          for (int64_t i = 0; i < in; ++i) y += xd[size_t(m * in + i)] * wd[size_t(o * in + i)];
          s += double(dy[size_t(m * out + o)]) * y;
        }
      return s;
    };
    const auto want_dx = test::central_differences(xd, loss);
    const auto want_dw = test::central_differences(wd, loss);  // [out, in]
    const auto want_db = test::central_differences(bd, loss);
    std::vector<float> want_dw_t(size_t(in * out)), ones_db(want_db.size());
    for (int64_t o = 0; o < out; ++o)
      for (int64_t i = 0; i < in; ++i)
        want_dw_t[size_t(i * out + o)] = 1.0f + want_dw[size_t(o * in + i)];
    for (size_t o = 0; o < want_db.size(); ++o) ones_db[o] = 1.0f + want_db[o];
    for (Context ctx : {Context::cpu(), Context::vulkan()}) {
      const std::string what = ctx.is_cpu() ? " cpu" : " vulkan";
      const LinearWeights lw = pack_linear(ctx, w.data(), b.data(), out, in);
      test::Guarded dx(ctx, {M, in}),
          dw(ctx, {in, out}, std::vector<float>(size_t(in * out), 1.0f)),
          db(ctx, {out}, std::vector<float>(size_t(out), 1.0f));
      linear_backward(ctx, ctx.from({M, out}, dy), ctx.from({M, in}, x), lw, &dx.tensor(),
                      &dw.tensor(), &db.tensor());
      test::expect_close(dx.read(), want_dx, 1e-5, "dx" + what);
      test::expect_close(dw.read(), want_dw_t, 1e-5, "dw_t (+= onto ones)" + what);
      test::expect_close(db.read(), ones_db, 1e-5, "db (+= onto ones)" + what);
    }
  }
}

}  // namespace
}  // namespace casg
