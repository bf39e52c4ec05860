// The forward pass of models/train/model.py (transformer.hpp):
//
//   x = tokens W_inᵀ + b_in                                     (T, d_in) -> (T, d_model)
//   r(δ) = fc2(PReLU(fc1(δ))) for δ = −(T−1) .. T−1              (2T−1, d_head), δ only
//   per layer:  h = LN1(x);  q, k, v = h W_qᵀ + b_q, ...        (split into heads)
//               logits_ij = (q_i·k_j + q_i·r(j−i)) / √d_head     every frame sees every frame
//               x += softmax_j(logits) v W_oᵀ + b_o
//               x += W_2 relu(W_1 LN2(x) + b_1) + b_2
//   out = LN_f(x) W_outᵀ + b_out                                 (T, d_model) -> (T, d_out)
//
// The arithmetic runs on the core's own float kernels (core/src/gemm.*): the weights are packed
// at load time into the panels the matrix product reads, Q, K and V are one product of
// (d_model, 3·d_model), the 1/√d_head is folded into W_q, r(δ) is computed once for every δ the
// model can meet, and the residual adds ride in the products' epilogues.
#include "silk/transformer.hpp"

#include <algorithm>
#include <cmath>

#include "gemm.hpp"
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

std::size_t count(int rows, int cols) { return static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols); }

/// `n` floats rounded up to whole panels of the matrix product, so that a bias can be read a
/// panel at a time.
std::size_t padded(int n) {
  const int nr = kernel::panel_width();
  return static_cast<std::size_t>((n + nr - 1) / nr * nr);
}

}  // namespace

Transformer::Transformer(const TransformerConfig& config, const TensorMap& weights, int max_tokens)
    : config_(config), max_tokens_(max_tokens) {
  const TransformerConfig& c = config_;
  if (c.layers < 1 || c.heads < 1 || c.d_model < 1 || c.d_ff < 1 || c.d_in < 1 || c.d_out < 1 ||
      c.d_model % c.heads != 0)
    throw Error("the model's sizes are inconsistent: d_model must be a positive multiple of heads");
  if (max_tokens < 1) throw Error("a transformer needs room for at least one token");
  const int dm = c.d_model, dh = c.d_head();

  // A Linear from PyTorch's (out, in) row-major W, i.e. Wᵀ (in, out) with strides (1, in),
  // packed into the product's panels; the bias zero-padded to whole panels.
  auto linear_from = [&](const std::vector<float>& w, const std::vector<float>& b, int in, int out) {
    Linear l;
    l.weight.resize(kernel::packed_size(in, out));
    kernel::pack(w.data(), 1, in, in, out, l.weight.data());
    l.bias.assign(padded(out), 0.0f);
    std::copy(b.begin(), b.end(), l.bias.begin());
    return l;
  };
  auto weight = [&](const std::string& name, int in, int out) { return tensor(weights, name + ".weight", {out, in}).values; };
  auto bias = [&](const std::string& name, int out) { return tensor(weights, name + ".bias", {out}).values; };
  auto linear_of = [&](const std::string& name, int in, int out) {
    return linear_from(weight(name, in, out), bias(name, out), in, out);
  };
  auto norm_of = [&](const std::string& name) {
    return Norm{tensor(weights, name + ".weight", {dm}).values, tensor(weights, name + ".bias", {dm}).values};
  };

  in_ = linear_of("inp", c.d_in, dm);
  for (int l = 0; l < c.layers; ++l) {
    const std::string p = "blocks." + std::to_string(l) + ".";
    Layer layer;
    layer.ln1 = norm_of(p + "ln1");
    layer.ln2 = norm_of(p + "ln2");
    // q, k, v as one (3·d_model, d_model) weight, rows q then k then v, so each token's row of
    // the product holds q | k | v and head h's part of each at columns h·d_head. W_q and b_q
    // are multiplied by the attention's 1/√d_head here, so the logits need no scaling.
    const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
    std::vector<float> w, b;
    for (const char* part : {"attn.q", "attn.k", "attn.v"}) {
      const float s = part == std::string("attn.q") ? scale : 1.0f;
      for (float v : weight(p + part, dm, dm)) w.push_back(v * s);
      for (float v : bias(p + part, dm)) b.push_back(v * s);
    }
    layer.qkv = linear_from(w, b, dm, 3 * dm);
    layer.out = linear_of(p + "attn.out", dm, dm);
    layer.ff1 = linear_of(p + "ff1", dm, c.d_ff);
    layer.ff2 = linear_of(p + "ff2", c.d_ff, dm);
    layers_.push_back(std::move(layer));
  }
  ln_f_ = norm_of("ln_f");
  head_ = linear_of("head", dm, c.d_out);

  const int T = max_tokens_, R = 2 * max_tokens_ - 1, nr = kernel::panel_width();
  x_.resize(count(T, dm));
  h_.resize(count(T, dm));
  y_.resize(count(T, dm));
  qkv_.resize(count(T, 3 * dm));
  ff_.resize(count(T, c.d_ff));
  // One head's logits and q·r(δ), laid out for the tokens of each forward (attention()); q·r
  // starts at a panel boundary at or below the first δ, so a row holds up to R + nr columns.
  logits_.resize(count(T, T));
  qr_.resize(count(T, R + nr));
  k_t_.resize(kernel::packed_size(dh, T));
  v_.resize(kernel::packed_size(T, dh));

  // r(δ) = fc2(PReLU(fc1(δ))) depends on δ alone: computed here once for every δ that
  // max_tokens tokens can meet, δ = −(T−1) .. T−1, and kept as the packed r(δ)ᵀ (d_head, R).
  const std::vector<float>& w1 = weight("rel.fc1", 1, dh);
  const std::vector<float>& b1 = bias("rel.fc1", dh);
  const float slope = tensor(weights, "rel.act.weight", {1}).values[0];
  std::vector<float> hidden(count(R, dh)), rel(count(R, dh));
  for (int i = 0; i < R; ++i) {
    const float delta = static_cast<float>(i - (T - 1));
    for (int d = 0; d < dh; ++d) {
      const float v = delta * w1[d] + b1[d];
      hidden[count(i, dh) + d] = v >= 0 ? v : slope * v;
    }
  }
  linear(linear_of("rel.fc2", dh, dh), hidden.data(), dh, R, dh, dh, rel.data(), dh);
  rel_t_.resize(kernel::packed_size(dh, R));
  kernel::pack(rel.data(), 1, dh, dh, R, rel_t_.data());
}

const char* Transformer::kernels() { return kernel::isa(); }

void Transformer::set_threads(int threads) {
  if (threads < 1) throw Error("the network needs at least one thread");
  threads_ = threads;
}

void Transformer::linear(const Linear& l, const float* x, int ldx, int T, int in, int out, float* y, int ldy,
                         Epilogue epilogue) const {
  kernel::Epilogue e;
  e.bias = l.bias.data();
  e.relu = epilogue == Epilogue::Relu;
  e.accumulate = epilogue == Epilogue::Accumulate;
  kernel::gemm(T, out, in, x, ldx, l.weight.data(), y, ldy, e, threads_);
}

void Transformer::attention(int T) {
  const int dm = config_.d_model, dh = config_.d_head(), ld = 3 * dm, nr = kernel::panel_width();
  // The columns of r(δ)ᵀ that T tokens read, δ = −(T−1) .. T−1, start at column
  // first = max_tokens − T of the table; the product starts at the panel boundary below it.
  const int first = max_tokens_ - T, from = first / nr * nr, columns = first - from + 2 * T - 1;
  const float* rel_t = rel_t_.data() + kernel::packed_size(dh, from);
  // qr_(i, c) = q_i·r(δ) with δ at table column from + c; logit (i, j) wants δ = j − i, at
  // table column max_tokens − 1 + j − i.
  const int offset = max_tokens_ - 1 - from;
  // Rows as long as this forward's, not the capacity's: a short window's rows then lie close.
  const int ld_logits = T, ld_qr = columns;
  const kernel::Epilogue plain;
  for (int head = 0; head < config_.heads; ++head) {
    const float* q = qkv_.data() + head * dh;  // row stride 3·d_model; scaled by 1/√d_head
    const float* k = q + dm;
    const float* v = q + 2 * dm;
    kernel::pack(k, 1, ld, dh, T, k_t_.data());  // kᵀ: (d, j) = k[j][d]
    kernel::gemm(T, T, dh, q, ld, k_t_.data(), logits_.data(), ld_logits, plain, threads_);
    kernel::gemm(T, columns, dh, q, ld, rel_t, qr_.data(), ld_qr, plain, threads_);
    kernel::relative_softmax(logits_.data(), ld_logits, qr_.data(), ld_qr, offset, T);
    kernel::pack(v, ld, 1, T, dh, v_.data());
    kernel::gemm(T, dh, T, logits_.data(), ld_logits, v_.data(), y_.data() + head * dh, dm, plain, threads_);
  }
}

void Transformer::forward(const float* tokens, int T, float* out) {
  if (T < 1 || T > max_tokens_)
    throw Error("the network takes 1 to " + std::to_string(max_tokens_) + " tokens, got " + std::to_string(T));
  const TransformerConfig& c = config_;
  const int dm = c.d_model;
  float* x = x_.data();
  float* h = h_.data();
  linear(in_, tokens, c.d_in, T, c.d_in, dm, x, dm);
  for (const Layer& layer : layers_) {
    kernel::layer_norm(x, dm, T, dm, layer.ln1.gain.data(), layer.ln1.bias.data(), c.ln_eps, h, dm);
    linear(layer.qkv, h, dm, T, dm, 3 * dm, qkv_.data(), 3 * dm);
    attention(T);
    linear(layer.out, y_.data(), dm, T, dm, dm, x, dm, Epilogue::Accumulate);  // x += attn
    kernel::layer_norm(x, dm, T, dm, layer.ln2.gain.data(), layer.ln2.bias.data(), c.ln_eps, h, dm);
    linear(layer.ff1, h, dm, T, dm, c.d_ff, ff_.data(), c.d_ff, Epilogue::Relu);
    linear(layer.ff2, ff_.data(), c.d_ff, T, c.d_ff, dm, x, dm, Epilogue::Accumulate);  // x += ff
  }
  kernel::layer_norm(x, dm, T, dm, ln_f_.gain.data(), ln_f_.bias.data(), c.ln_eps, h, dm);
  linear(head_, h, dm, T, dm, c.d_out, out, c.d_out);
}

}  // namespace silk
