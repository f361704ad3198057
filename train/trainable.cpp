#include "train/trainable.hpp"

#include "core/error.hpp"
#include "kernels/transpose.hpp"
#include "kernels/vq_train.hpp"

namespace casg::train {

LinearGrads Trainable::linear(Context& ctx, const std::string& name, LinearWeights& lw,
                              int64_t in) {
  if (in <= 0) in = lw.in;
  LinearGrads g{ctx.zeros({lw.in, lw.out}), lw.bias.empty() ? Tensor() : ctx.zeros({lw.out})};
  set_.add(ctx, name + ".weight", lw.w_t, g.w_t);
  slots_.push_back({Slot::LinearT, name + ".weight", lw.w_t, lw.in, lw.out, in});
  if (!lw.bias.empty()) {
    set_.add(ctx, name + ".bias", lw.bias, g.b);
    slots_.push_back({Slot::Plain, name + ".bias", lw.bias});
  }
  LinearWeights* p = &lw;
  refresh_.push_back([p](Context& c) { transpose(c, p->w_t, p->w); });
  return g;
}

GruGrads Trainable::gru(Context& ctx, const std::string& name, GruWeights& w, int64_t in) {
  GruGrads g = gru_grads(ctx, w);
  for (size_t l = 0; l < w.layers.size(); ++l) {
    GruLayer& L = w.layers[l];
    const std::string k = std::to_string(l);
    set_.add(ctx, name + ".weight_ih_l" + k, L.ih.w, g.layers[l].w_ih);
    set_.add(ctx, name + ".weight_hh_l" + k, L.hh.w, g.layers[l].w_hh);
    set_.add(ctx, name + ".bias_ih_l" + k, L.ih.bias, g.layers[l].b_ih);
    set_.add(ctx, name + ".bias_hh_l" + k, L.b_hh, g.layers[l].b_hh);
    slots_.push_back(
        {Slot::GruW, name + ".weight_ih_l" + k, L.ih.w, L.ih.out, L.ih.in, l == 0 ? in : L.ih.in});
    slots_.push_back({Slot::GruW, name + ".weight_hh_l" + k, L.hh.w, L.hh.out, L.hh.in, L.hh.in});
    slots_.push_back({Slot::Plain, name + ".bias_ih_l" + k, L.ih.bias});
    slots_.push_back({Slot::Plain, name + ".bias_hh_l" + k, L.b_hh});
    GruLayer* p = &L;
    refresh_.push_back([p](Context& c) {
      transpose(c, p->ih.w, p->ih.w_t);
      transpose(c, p->hh.w, p->hh.w_t);
    });
  }
  return g;
}

AttentionGrads Trainable::attention(Context& ctx, const std::string& name, AttentionWeights& w) {
  AttentionGrads g = attention_grads(ctx, w);
  const int64_t E = w.embed;
  set_.add(ctx, name + ".in_proj_weight", w.in_proj.w_t, g.in_w_t);
  set_.add(ctx, name + ".in_proj_bias", w.in_proj.bias, g.in_b);
  set_.add(ctx, name + ".out_proj.weight", w.out_proj.w_t, g.out_w_t);
  set_.add(ctx, name + ".out_proj.bias", w.out_proj.bias, g.out_b);
  slots_.push_back({Slot::LinearT, name + ".in_proj_weight", w.in_proj.w_t, E, 3 * E, E});
  slots_.push_back({Slot::Plain, name + ".in_proj_bias", w.in_proj.bias});
  slots_.push_back({Slot::LinearT, name + ".out_proj.weight", w.out_proj.w_t, E, E, E});
  slots_.push_back({Slot::Plain, name + ".out_proj.bias", w.out_proj.bias});
  AttentionWeights* p = &w;
  refresh_.push_back([p](Context& c) {
    transpose(c, p->in_proj.w_t, p->in_proj.w);
    transpose(c, p->out_proj.w_t, p->out_proj.w);
  });
  return g;
}

Tensor Trainable::plain(Context& ctx, const std::string& name, Tensor& t,
                        std::function<void(Context&)> refresh) {
  Tensor g = ctx.zeros(t.shape());
  set_.add(ctx, name, t, g);
  slots_.push_back({Slot::Plain, name, t});
  if (refresh) refresh_.push_back(std::move(refresh));
  return g;
}

void Trainable::refresh(Context& ctx) {
  for (auto& f : refresh_) f(ctx);
}

void Trainable::to_host(Context& ctx, model::HostParams& out) const {
  for (const Slot& s : slots_) {
    const std::vector<float> v = ctx.read(s.t);
    model::HostParam& h = out[s.host_name];
    std::vector<float> d;
    if (s.kind == Slot::Plain) {
      d = v;
      if (h.shape.empty()) h.shape = s.t.shape();
    } else if (s.kind == Slot::LinearT) {  // [in_p, out] -> [out, keep]
      d.resize(size_t(s.cols * s.keep));
      for (int64_t o = 0; o < s.cols; ++o)
        for (int64_t i = 0; i < s.keep; ++i) d[size_t(o * s.keep + i)] = v[size_t(i * s.cols + o)];
      h.shape = {s.cols, s.keep};
    } else {  // [rows, in_p] -> [rows, keep]
      d.resize(size_t(s.rows * s.keep));
      for (int64_t r = 0; r < s.rows; ++r)
        for (int64_t i = 0; i < s.keep; ++i) d[size_t(r * s.keep + i)] = v[size_t(r * s.cols + i)];
      h.shape = {s.rows, s.keep};
    }
    check(shape_numel(h.shape) == int64_t(d.size()),
          "train: " + s.host_name + " has the wrong size");
    h.data = std::move(d);
  }
}

void Trainable::to_model(Context& ctx, model::HostParams& params) const {
  model::HostParams trained;
  to_host(ctx, trained);
  for (auto& [name, t] : trained) {
    auto it = params.find(name);
    if (it == params.end()) continue;
    check(int64_t(t.data.size()) == shape_numel(it->second.shape),
          "train: " + name + " has " + std::to_string(t.data.size()) +
              " values, the model's tensor " + shape_str(it->second.shape));
    it->second.data = std::move(t.data);
  }
}

void Trainable::from_host(Context& ctx, const model::HostParams& params) {
  std::vector<std::vector<float>> values;
  values.reserve(slots_.size());
  std::vector<std::pair<Tensor*, const float*>> writes;
  for (const Slot& s : slots_) {
    auto it = params.find(s.host_name);
    check(it != params.end(), "train: no tensor '" + s.host_name + "' to restore");
    const std::vector<float>& h = it->second.data;
    const int64_t want = s.kind == Slot::Plain     ? s.t.numel()
                         : s.kind == Slot::LinearT ? s.cols * s.keep
                                                   : s.rows * s.keep;
    check(int64_t(h.size()) == want, "train: tensor '" + s.host_name + "' has " +
                                         std::to_string(h.size()) + " values, expected " +
                                         std::to_string(want));
    std::vector<float> d(static_cast<size_t>(s.t.numel()), 0.0f);  // padding columns stay 0
    if (s.kind == Slot::Plain) {
      d = h;
    } else if (s.kind == Slot::LinearT) {  // [out, keep] -> [in_p, out]
      for (int64_t o = 0; o < s.cols; ++o)
        for (int64_t i = 0; i < s.keep; ++i) d[size_t(i * s.cols + o)] = h[size_t(o * s.keep + i)];
    } else {  // [rows, keep] -> [rows, in_p]
      for (int64_t r = 0; r < s.rows; ++r)
        for (int64_t i = 0; i < s.keep; ++i) d[size_t(r * s.cols + i)] = h[size_t(r * s.keep + i)];
    }
    values.push_back(std::move(d));
  }
  // A slot's tensor is a handle to the module's: the writes reach the trained weights.
  for (size_t i = 0; i < slots_.size(); ++i) writes.push_back({&slots_[i].t, values[i].data()});
  ctx.write(writes);
  refresh(ctx);
}

void Trainable::Registrar::tensor(const std::string& name, const std::vector<int64_t>&, model::Init,
                                  double, Tensor& t, Tensor& grad) {
  grad = t_.plain(ctx_, name, t);
}

void Trainable::Registrar::linear(const std::string& name, int64_t, int64_t in, int64_t,
                                  LinearWeights& w, LinearGrads& grad) {
  grad = t_.linear(ctx_, name, w, in);
}

void Trainable::Registrar::gru(const std::string& name, int64_t in, int64_t, int, int64_t,
                               GruWeights& w, GruGrads& grad) {
  grad = t_.gru(ctx_, name, w, in);
}

void Trainable::Registrar::attention(const std::string& name, int64_t, AttentionWeights& w,
                                     AttentionGrads& grad) {
  grad = t_.attention(ctx_, name, w);
}

void Trainable::Registrar::codebook(const std::string& name, int64_t, int64_t, VqCodebook& cb,
                                    Tensor& grad) {
  VqCodebook* p = &cb;
  grad = t_.plain(ctx_, name, cb.codes, [p](Context& c) { vq_refresh_codebook(c, *p); });
}

// Statistics are set from data, not trained.
void Trainable::Registrar::statistic(const std::string&, int64_t, model::Init,
                                     std::vector<float>&) {}

}  // namespace casg::train
