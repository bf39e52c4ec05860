#include "silk/transformer.hpp"

#include <cmath>

#include "silk/error.hpp"

namespace silk {
namespace {

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + ")";
}

const Tensor& tensor(const TensorMap& weights, const std::string& name, std::vector<std::int64_t> shape) {
  const auto it = weights.find(name);
  if (it == weights.end()) throw Error("the model has no tensor '" + name + "'");
  if (it->second.shape != shape)
    throw Error("tensor '" + name + "' has shape " + shape_text(it->second.shape) + ", expected " +
                shape_text(shape));
  return it->second;
}

Eigen::RowVectorXf vector(const TensorMap& weights, const std::string& name, int size) {
  const Tensor& t = tensor(weights, name, {size});
  return Eigen::Map<const Eigen::RowVectorXf>(t.values.data(), size);
}

}  // namespace

Transformer::Transformer(const TransformerConfig& config, const TensorMap& weights, int max_tokens)
    : config_(config), max_tokens_(max_tokens) {
  const TransformerConfig& c = config_;
  if (c.layers < 1 || c.heads < 1 || c.d_model < 1 || c.d_ff < 1 || c.d_in < 1 || c.d_out < 1 ||
      c.d_model % c.heads != 0)
    throw Error("the model's sizes are inconsistent: d_model must be a positive multiple of heads");
  if (max_tokens < 1) throw Error("a transformer needs room for at least one token");

  auto linear_of = [&](const std::string& name, int in, int out) {
    const Tensor& w = tensor(weights, name + ".weight", {out, in});
    // PyTorch stores W as (out, in) row-major, which is Wᵀ (in, out) column-major.
    return Linear{Eigen::Map<const Eigen::MatrixXf>(w.values.data(), in, out), vector(weights, name + ".bias", out)};
  };
  auto norm_of = [&](const std::string& name) {
    return Norm{vector(weights, name + ".weight", c.d_model), vector(weights, name + ".bias", c.d_model)};
  };
  const int dh = c.d_head();
  in_ = linear_of("inp", c.d_in, c.d_model);
  rel1_ = linear_of("rel.fc1", 1, dh);
  rel2_ = linear_of("rel.fc2", dh, dh);
  rel_slope_ = tensor(weights, "rel.act.weight", {1}).values[0];
  for (int l = 0; l < c.layers; ++l) {
    const std::string p = "blocks." + std::to_string(l) + ".";
    layers_.push_back({norm_of(p + "ln1"), norm_of(p + "ln2"), linear_of(p + "attn.q", c.d_model, c.d_model),
                       linear_of(p + "attn.k", c.d_model, c.d_model), linear_of(p + "attn.v", c.d_model, c.d_model),
                       linear_of(p + "attn.out", c.d_model, c.d_model), linear_of(p + "ff1", c.d_model, c.d_ff),
                       linear_of(p + "ff2", c.d_ff, c.d_model)});
  }
  ln_f_ = norm_of("ln_f");
  head_ = linear_of("head", c.d_model, c.d_out);

  const int T = max_tokens_, R = 2 * max_tokens_ - 1;
  for (Rows* m : {&x_, &h_, &q_, &k_, &v_, &y_}) m->resize(T, c.d_model);
  ff_.resize(T, c.d_ff);
  out_.resize(T, c.d_out);
  delta_.resize(R, 1);
  rel_hidden_.resize(R, dh);
  rel_.resize(R, dh);
  qr_.resize(T, R);
  logits_.resize(T, T);
}

void Transformer::set_threads(int threads) {
  if (threads < 1) throw Error("the network needs at least one thread");
  threads_ = threads;
}

void Transformer::linear(const Linear& l, const Rows& x, Rows& y, int T) const {
  y.topRows(T).noalias() = x.topRows(T) * l.weight_t;
  y.topRows(T).rowwise() += l.bias;
}

void Transformer::layer_norm(const Norm& n, const Rows& x, Rows& y, int T) const {
  const float inv_d = 1.0f / static_cast<float>(x.cols());
  for (int t = 0; t < T; ++t) {
    const auto row = x.row(t);
    const float mean = row.sum() * inv_d;
    const float var = (row.array() - mean).square().sum() * inv_d;  // biased, as PyTorch
    const float scale = 1.0f / std::sqrt(var + config_.ln_eps);
    y.row(t) = ((row.array() - mean) * scale * n.gain.array() + n.bias.array()).matrix();
  }
}

void Transformer::relative_encoding(int T) {
  const int R = 2 * T - 1;
  for (int i = 0; i < R; ++i) delta_(i, 0) = static_cast<float>(i - (T - 1));  // δ = −(T−1) .. T−1
  linear(rel1_, delta_, rel_hidden_, R);
  rel_hidden_.topRows(R) = rel_hidden_.topRows(R).unaryExpr([s = rel_slope_](float v) { return v >= 0 ? v : s * v; });
  linear(rel2_, rel_hidden_, rel_, R);
}

void Transformer::attention(const Layer& layer, int T) {
  const int dh = config_.d_head(), R = 2 * T - 1;
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  linear(layer.q, h_, q_, T);
  linear(layer.k, h_, k_, T);
  linear(layer.v, h_, v_, T);
  for (int head = 0; head < config_.heads; ++head) {
    const auto q = q_.block(0, head * dh, T, dh);
    const auto k = k_.block(0, head * dh, T, dh);
    const auto v = v_.block(0, head * dh, T, dh);
    // q_i·r(δ) for every δ at once; logit (i, j) reads δ = j − i, column j − i + T − 1.
    qr_.topLeftCorner(T, R).noalias() = q * rel_.topRows(R).transpose();
    logits_.topLeftCorner(T, T).noalias() = q * k.transpose();
    for (int i = 0; i < T; ++i) {
      auto row = logits_.row(i).head(T);
      row += qr_.row(i).segment(T - 1 - i, T);
      row *= scale;
      const float top = row.maxCoeff();
      row = (row.array() - top).exp().matrix();
      row /= row.sum();
    }
    y_.block(0, head * dh, T, dh).noalias() = logits_.topLeftCorner(T, T) * v;
  }
  linear(layer.out, y_, h_, T);
  x_.topRows(T) += h_.topRows(T);
}

void Transformer::forward(const float* tokens, int T, float* out) {
  if (T < 1 || T > max_tokens_)
    throw Error("the network takes 1 to " + std::to_string(max_tokens_) + " tokens, got " + std::to_string(T));
  const TransformerConfig& c = config_;
  Eigen::setNbThreads(threads_);
  x_.topRows(T).noalias() = Eigen::Map<const Rows>(tokens, T, c.d_in) * in_.weight_t;
  x_.topRows(T).rowwise() += in_.bias;
  relative_encoding(T);
  for (const Layer& layer : layers_) {
    layer_norm(layer.ln1, x_, h_, T);
    attention(layer, T);
    layer_norm(layer.ln2, x_, h_, T);
    linear(layer.ff1, h_, ff_, T);
    ff_.topRows(T) = ff_.topRows(T).cwiseMax(0.0f);
    linear(layer.ff2, ff_, y_, T);
    x_.topRows(T) += y_.topRows(T);
  }
  layer_norm(ln_f_, x_, h_, T);
  Eigen::Map<Rows>(out, T, c.d_out).noalias() = h_.topRows(T) * head_.weight_t;
  Eigen::Map<Rows>(out, T, c.d_out).rowwise() += head_.bias;
}

}  // namespace silk
