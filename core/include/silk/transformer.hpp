// SILK's network, run by the core: the forward pass of models/train/model.py in float32, on
// the core's own kernels (the operations are listed in models/train/README.md, "The network").
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace silk {

struct TransformerConfig {
  int layers = 0, heads = 0, d_model = 0, d_ff = 0, d_in = 0, d_out = 0;
  float ln_eps = 1e-5f;
  int d_head() const { return heads > 0 ? d_model / heads : 0; }
};

/// A float32 tensor, row-major, as PyTorch's state_dict holds it.
struct Tensor {
  std::vector<std::int64_t> shape;
  std::vector<float> values;
};
using TensorMap = std::map<std::string, Tensor>;

class Transformer {
 public:
  /// Takes the tensors by their state_dict names (inp.weight, blocks.0.attn.q.weight, ...).
  /// Throws silk::Error naming the first tensor that is missing or has the wrong shape. Every
  /// buffer for up to `max_tokens` tokens is allocated here, so forward() allocates nothing.
  Transformer(const TransformerConfig& config, const TensorMap& weights, int max_tokens = 256);

  /// `tokens`: T rows of d_in floats (normalised features); `out`: T rows of d_out floats.
  /// 1 <= T <= max_tokens().
  void forward(const float* tokens, int T, float* out);

  /// Threads for the matrix products (their column panels split over OpenMP threads where the
  /// build has OpenMP; one thread, the default, where it has not).
  void set_threads(int threads);
  int threads() const { return threads_; }

  /// The kernels' code path in this build: "avx512", "avx2", "wasm-simd128", "sse2" or "portable".
  static const char* kernels();

  const TransformerConfig& config() const { return config_; }
  int max_tokens() const { return max_tokens_; }

 private:
  struct Linear {
    std::vector<float> weight;  // Wᵀ (in, out), packed in panels (kernel::pack)
    std::vector<float> bias;    // out floats, zero-padded to whole panels
  };
  struct Norm {
    std::vector<float> gain, bias;
  };
  struct Layer {
    Norm ln1, ln2;
    Linear qkv;  // [W_q/√d_head; W_k; W_v]: q, k and v of every head in one product
    Linear out, ff1, ff2;
  };

  /// What a product does after adding the bias: store y = xWᵀ + b, store ReLU of it, or add it
  /// into y (the residual stream).
  enum class Epilogue { Store, Relu, Accumulate };
  void linear(const Linear& l, const float* x, int ldx, int T, int in, int out, float* y, int ldy,
              Epilogue epilogue = Epilogue::Store) const;
  void attention(int T);

  TransformerConfig config_;
  int max_tokens_;
  int threads_ = 1;
  Linear in_, head_;
  std::vector<Layer> layers_;
  Norm ln_f_;
  // q·r(δ) reads r(δ)ᵀ for δ = −(max_tokens−1) .. max_tokens−1, packed: (d_head, 2·max_tokens−1).
  std::vector<float> rel_t_;
  // Buffers, sized for max_tokens_ once: the residual stream x, the normed h, q|k|v, the heads'
  // outputs y, the feed-forward's hidden ff, one head's logits and q·r and its packed kᵀ and v.
  std::vector<float> x_, h_, qkv_, y_, ff_, logits_, qr_, k_t_, v_;
};

}  // namespace silk
