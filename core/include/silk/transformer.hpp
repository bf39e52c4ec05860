// SILK's network, run by the core: the forward pass of models/train/model.py in float32.
//
//   x = tokens W_inᵀ + b_in                                     (T, d_in) -> (T, d_model)
//   r(δ) = fc2(PReLU(fc1(δ))) for δ = −(T−1) .. T−1              once per call, (2T−1, d_head)
//   per layer:  h = LN1(x);  q, k, v = h W_qᵀ + b_q, ...        (split into heads)
//               logits_ij = (q_i·k_j + q_i·r(j−i)) / √d_head     every frame sees every frame
//               x += softmax_j(logits) v W_oᵀ + b_o
//               x += W_2 relu(W_1 LN2(x) + b_1) + b_2
//   out = LN_f(x) W_outᵀ + b_out                                 (T, d_model) -> (T, d_out)
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>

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

  /// Threads for the matrix products (Eigen's, through OpenMP where the build has it; 1, the
  /// default, where it has not). Eigen's setting is process-wide: forward() applies this
  /// instance's before it runs.
  void set_threads(int threads);
  int threads() const { return threads_; }

  const TransformerConfig& config() const { return config_; }
  int max_tokens() const { return max_tokens_; }

 private:
  using Rows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  struct Linear {
    Eigen::MatrixXf weight_t;  // Wᵀ: (in, out), so that y = x Wᵀ + b is one product
    Eigen::RowVectorXf bias;
  };
  struct Norm {
    Eigen::RowVectorXf gain, bias;
  };
  struct Layer {
    Norm ln1, ln2;
    Linear q, k, v, out, ff1, ff2;
  };

  void linear(const Linear& l, const Rows& x, Rows& y, int T) const;
  void layer_norm(const Norm& n, const Rows& x, Rows& y, int T) const;
  void relative_encoding(int T);
  void attention(const Layer& layer, int T);

  TransformerConfig config_;
  int max_tokens_;
  int threads_ = 1;
  Linear in_, head_, rel1_, rel2_;
  float rel_slope_ = 0.25f;
  std::vector<Layer> layers_;
  Norm ln_f_;
  // Buffers, sized for max_tokens_ once.
  Rows x_, h_, q_, k_, v_, y_, ff_, rel_, rel_hidden_, qr_, logits_, out_, delta_;
};

}  // namespace silk
