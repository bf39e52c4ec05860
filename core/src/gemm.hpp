// The transformer's float kernels (internal to the core): one matrix product with a fused
// epilogue, and the row operations around it (layer norm, the attention's softmax).
//
//   C = A · B (+ bias) (then ReLU) (C += ... instead of C = ...)
//
// A is M×K, row-major with a row stride (the activations: a few dozen tokens). B is K×N, and
// it is *packed*: cut into panels of panel_width() columns, each panel stored k-major
// (panel p holds columns p·NR .. p·NR+NR−1, K rows of NR floats, zero-padded past N). The
// weights are packed once at load time; the attention packs its small per-head operands as it
// goes. C is M×N, row-major with a row stride; only its M×N floats are written.
//
// One code path is compiled per build, chosen by the target's macros: AVX-512, AVX2+FMA,
// WebAssembly SIMD128, or portable C++ (which the compiler vectorises as it can). Everything
// is single-pass over caller-owned memory: nothing here allocates.
#pragma once
#include <cstddef>

namespace silk::kernel {

/// NR: the width of a packed panel of B, in floats (32 with AVX-512, 16 with AVX2, 16 in wasm).
int panel_width();
/// Which code path this build compiled ("avx512", "avx2", "wasm-simd128", "portable").
const char* isa();

/// Floats that a packed K×N matrix takes: K · N rounded up to panels.
std::size_t packed_size(int K, int N);
/// Packs the K×N matrix whose element (k, n) is src[k·row_stride + n·col_stride]. PyTorch's
/// Linear weight W (out, in) is Wᵀ with row_stride 1, col_stride in.
void pack(const float* src, std::ptrdiff_t row_stride, std::ptrdiff_t col_stride, int K, int N, float* packed);

struct Epilogue {
  const float* bias = nullptr;  // N floats, read up to N rounded up to panels (pad it); or none
  bool relu = false;            // max(0, ·) after the bias
  bool accumulate = false;      // C += A·B + bias rather than C = A·B + bias (residuals)
};

/// C = A·B with the epilogue. `threads` > 1 splits the panels of B over OpenMP threads where
/// the build has OpenMP.
void gemm(int M, int N, int K, const float* A, int lda, const float* packed_B, float* C, int ldc,
          const Epilogue& epilogue, int threads = 1);

/// y = LayerNorm(x)·gain + bias over rows of n floats (biased variance, as PyTorch).
void layer_norm(const float* x, int ldx, int rows, int n, const float* gain, const float* bias, float eps,
                float* y, int ldy);

/// The attention's softmax with the relative-position term, in place, row by row:
///   logits[i][j] = softmax_j(logits[i][j] + qr[i][offset − i + j])     i, j < T
/// (qr's column offset − i + j holds q_i·r(j − i); the scale is in q already).
void relative_softmax(float* logits, int ld_logits, const float* qr, int ld_qr, int offset, int T);

}  // namespace silk::kernel
