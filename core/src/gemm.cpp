#include "gemm.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
#if defined(__GNUC__) && !defined(__clang__)
// GCC 12 warns about its own AVX-512 intrinsics (their deliberately undefined vectors) as they
// are inlined: a known false positive. The pragma must stand before the header's lines.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>
#elif defined(__wasm_simd128__)
#include <wasm_simd128.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace silk::kernel {
namespace {

// ---------------------------------------------------------------------------------------------
// The vector type of this build. V holds W floats; the few operations below are all the
// kernels use, so a new instruction set is one more block like these.
//
// MR × NV is the register tile of the matrix product: MR rows of A times NV vectors of B's
// panel, MR·NV accumulators held in registers through the whole K loop. The products here are
// small (M = the tokens, a few dozen), so natively the tile is as tall as the register file
// allows and the panel only two vectors wide: little padding on narrow outputs, many
// independent FMA chains to hide their latency.
// ---------------------------------------------------------------------------------------------
#if defined(__AVX512F__)
constexpr const char* kIsa = "avx512";
using V = __m512;
constexpr int W = 16;
constexpr int MR = 12, NV = 2;  // 24 accumulators + 2 panel loads + 1 broadcast of 32 zmm
inline V vzero() { return _mm512_setzero_ps(); }
inline V vset1(float x) { return _mm512_set1_ps(x); }
inline V vbroadcast(const float* p) { return _mm512_set1_ps(*p); }  // vbroadcastss from memory
inline V vload(const float* p) { return _mm512_loadu_ps(p); }
inline void vstore(float* p, V v) { _mm512_storeu_ps(p, v); }
inline V vadd(V a, V b) { return _mm512_add_ps(a, b); }
inline V vsub(V a, V b) { return _mm512_sub_ps(a, b); }
inline V vmul(V a, V b) { return _mm512_mul_ps(a, b); }
inline V vfma(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }  // a·b + c
inline V vmax(V a, V b) { return _mm512_max_ps(a, b); }
inline V vmin(V a, V b) { return _mm512_min_ps(a, b); }
inline V vround(V a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
inline V vpow2(V n) {  // 2^n for integral n in [−127, 127]: n + 127 into the exponent bits (0 at −127)
  return _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_add_epi32(_mm512_cvtps_epi32(n), _mm512_set1_epi32(127)), 23));
}
inline float vsum(V v) { return _mm512_reduce_add_ps(v); }
inline float vhmax(V v) { return _mm512_reduce_max_ps(v); }

#elif defined(__AVX2__) && defined(__FMA__)
constexpr const char* kIsa = "avx2";
using V = __m256;
constexpr int W = 8;
constexpr int MR = 6, NV = 2;  // 12 accumulators + 2 panel loads + 1 broadcast of 16 ymm
inline V vzero() { return _mm256_setzero_ps(); }
inline V vset1(float x) { return _mm256_set1_ps(x); }
inline V vbroadcast(const float* p) { return _mm256_broadcast_ss(p); }
inline V vload(const float* p) { return _mm256_loadu_ps(p); }
inline void vstore(float* p, V v) { _mm256_storeu_ps(p, v); }
inline V vadd(V a, V b) { return _mm256_add_ps(a, b); }
inline V vsub(V a, V b) { return _mm256_sub_ps(a, b); }
inline V vmul(V a, V b) { return _mm256_mul_ps(a, b); }
inline V vfma(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
inline V vmax(V a, V b) { return _mm256_max_ps(a, b); }
inline V vmin(V a, V b) { return _mm256_min_ps(a, b); }
inline V vround(V a) { return _mm256_round_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
inline V vpow2(V n) {
  return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23));
}
inline float vsum(V v) {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(s, _mm_movehdup_ps(s)));
}
inline float vhmax(V v) {
  __m128 s = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_max_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_max_ss(s, _mm_movehdup_ps(s)));
}

#elif defined(__wasm_simd128__)
// WebAssembly SIMD128: 4 lanes, no FMA (a multiply and an add). The engines map v128 onto the
// 16 xmm registers of x86-64, some of them their own, so the tile keeps to 8 accumulators, 2
// rows by 4 vectors: measured in Node 20 against 1-8 rows by 1-8 vectors, this is the fastest
// (4×2 and 5×2 come 15% behind; 3×4 and 4×3 spill and run at half speed).
constexpr const char* kIsa = "wasm-simd128";
using V = v128_t;
constexpr int W = 4;
constexpr int MR = 2, NV = 4;
inline V vzero() { return wasm_f32x4_splat(0.0f); }
inline V vset1(float x) { return wasm_f32x4_splat(x); }
inline V vbroadcast(const float* p) { return wasm_v128_load32_splat(p); }
inline V vload(const float* p) { return wasm_v128_load(p); }
inline void vstore(float* p, V v) { wasm_v128_store(p, v); }
inline V vadd(V a, V b) { return wasm_f32x4_add(a, b); }
inline V vsub(V a, V b) { return wasm_f32x4_sub(a, b); }
inline V vmul(V a, V b) { return wasm_f32x4_mul(a, b); }
inline V vfma(V a, V b, V c) { return wasm_f32x4_add(wasm_f32x4_mul(a, b), c); }
inline V vmax(V a, V b) { return wasm_f32x4_pmax(a, b); }  // no NaN care: plain maxps
inline V vmin(V a, V b) { return wasm_f32x4_pmin(a, b); }
inline V vround(V a) { return wasm_f32x4_nearest(a); }
inline V vpow2(V n) {
  return wasm_i32x4_shl(wasm_i32x4_add(wasm_i32x4_trunc_sat_f32x4(n), wasm_i32x4_splat(127)), 23);
}
inline float vsum(V v) {
  return (wasm_f32x4_extract_lane(v, 0) + wasm_f32x4_extract_lane(v, 1)) +
         (wasm_f32x4_extract_lane(v, 2) + wasm_f32x4_extract_lane(v, 3));
}
inline float vhmax(V v) {
  return std::max(std::max(wasm_f32x4_extract_lane(v, 0), wasm_f32x4_extract_lane(v, 1)),
                  std::max(wasm_f32x4_extract_lane(v, 2), wasm_f32x4_extract_lane(v, 3)));
}

#elif defined(__SSE2__)
// SSE2, every x86-64 (a build without -march=native): 4 lanes, no FMA, 16 xmm registers.
constexpr const char* kIsa = "sse2";
using V = __m128;
constexpr int W = 4;
constexpr int MR = 4, NV = 2;  // 8 accumulators + 2 panel loads + 1 broadcast of 16 xmm
inline V vzero() { return _mm_setzero_ps(); }
inline V vset1(float x) { return _mm_set1_ps(x); }
inline V vbroadcast(const float* p) { return _mm_load1_ps(p); }
inline V vload(const float* p) { return _mm_loadu_ps(p); }
inline void vstore(float* p, V v) { _mm_storeu_ps(p, v); }
inline V vadd(V a, V b) { return _mm_add_ps(a, b); }
inline V vsub(V a, V b) { return _mm_sub_ps(a, b); }
inline V vmul(V a, V b) { return _mm_mul_ps(a, b); }
inline V vfma(V a, V b, V c) { return _mm_add_ps(_mm_mul_ps(a, b), c); }
inline V vmax(V a, V b) { return _mm_max_ps(a, b); }
inline V vmin(V a, V b) { return _mm_min_ps(a, b); }
// Nearest integer through int32 (the default rounding mode); exp's inputs are clamped first.
inline V vround(V a) { return _mm_cvtepi32_ps(_mm_cvtps_epi32(a)); }
inline V vpow2(V n) {
  return _mm_castsi128_ps(_mm_slli_epi32(_mm_add_epi32(_mm_cvtps_epi32(n), _mm_set1_epi32(127)), 23));
}
inline float vsum(V v) {
  const V s = _mm_add_ps(v, _mm_movehl_ps(v, v));
  return _mm_cvtss_f32(_mm_add_ss(s, _mm_shuffle_ps(s, s, 1)));
}
inline float vhmax(V v) {
  const V s = _mm_max_ps(v, _mm_movehl_ps(v, v));
  return _mm_cvtss_f32(_mm_max_ss(s, _mm_shuffle_ps(s, s, 1)));
}

#else
// Portable C++ (other CPUs): a 4-float struct in plain loops, for the compiler to vectorise.
constexpr const char* kIsa = "portable";
constexpr int W = 4;
struct V {
  float f[W];
};
constexpr int MR = 4, NV = 2;
template <typename F>
inline V vmap(F f) {
  V r;
  for (int i = 0; i < W; ++i) r.f[i] = f(i);
  return r;
}
inline V vzero() { return vmap([](int) { return 0.0f; }); }
inline V vset1(float x) { return vmap([x](int) { return x; }); }
inline V vbroadcast(const float* p) { return vset1(*p); }
inline V vload(const float* p) { return vmap([p](int i) { return p[i]; }); }
inline void vstore(float* p, V v) {
  for (int i = 0; i < W; ++i) p[i] = v.f[i];
}
inline V vadd(V a, V b) { return vmap([&](int i) { return a.f[i] + b.f[i]; }); }
inline V vsub(V a, V b) { return vmap([&](int i) { return a.f[i] - b.f[i]; }); }
inline V vmul(V a, V b) { return vmap([&](int i) { return a.f[i] * b.f[i]; }); }
inline V vfma(V a, V b, V c) { return vmap([&](int i) { return a.f[i] * b.f[i] + c.f[i]; }); }
inline V vmax(V a, V b) { return vmap([&](int i) { return a.f[i] > b.f[i] ? a.f[i] : b.f[i]; }); }
inline V vmin(V a, V b) { return vmap([&](int i) { return a.f[i] < b.f[i] ? a.f[i] : b.f[i]; }); }
inline V vround(V a) { return vmap([&](int i) { return std::nearbyint(a.f[i]); }); }
inline V vpow2(V n) {
  return vmap([&](int i) { return n.f[i] <= -127.0f ? 0.0f : std::ldexp(1.0f, static_cast<int>(n.f[i])); });
}
inline float vsum(V v) { return (v.f[0] + v.f[1]) + (v.f[2] + v.f[3]); }
inline float vhmax(V v) { return std::max(std::max(v.f[0], v.f[1]), std::max(v.f[2], v.f[3])); }
#endif

constexpr int NR = NV * W;

/// e^x, lane by lane: Cephes' expf (as Eigen's), a degree-6 polynomial on x − n·ln2 times 2^n,
/// about 1 ulp. x is clamped to [−88, 88.3]; where n comes to −127 (e^x < 2^−126, denormal),
/// the 2^n built below has exponent bits 0 and e^x comes out exactly 0, as the softmax's far
/// tail should: a denormal would cost many cycles in every product it meets afterwards.
inline V vexp(V x) {
  x = vmin(vmax(x, vset1(-88.0f)), vset1(88.3f));
  const V n = vround(vmul(x, vset1(1.44269504088896341f)));
  V r = vfma(n, vset1(-0.693359375f), x);  // x − n·ln2 in two steps (ln2 = C1 + C2)
  r = vfma(n, vset1(2.12194440e-4f), r);
  V p = vset1(1.9875691500e-4f);
  p = vfma(p, r, vset1(1.3981999507e-3f));
  p = vfma(p, r, vset1(8.3334519073e-3f));
  p = vfma(p, r, vset1(4.1665795894e-2f));
  p = vfma(p, r, vset1(1.6666665459e-1f));
  p = vfma(p, r, vset1(5.0000001201e-1f));
  const V y = vfma(p, vmul(r, r), vadd(r, vset1(1.0f)));
  return vmul(y, vpow2(n));
}

// ---------------------------------------------------------------------------------------------
// The matrix product.
// ---------------------------------------------------------------------------------------------

/// One register tile: m rows (m <= MR) of A times one panel of B, K deep, then the epilogue.
/// `a`: the m rows, row i at a + i·lda (each step broadcasts one float of each row straight
/// from A: repacking A costs more than it saves at these sizes); `b`: the panel (b[k·NR + j]). `n` <= NR: the panel's columns that are real (the last panel
/// of an N that is no multiple of NR goes through a small buffer so that C's neighbours and
/// its end are never touched).
template <int m>
void tile(int K, const float* a, int lda, const float* b, float* c, int ldc, int n, const float* bias,
          const Epilogue& e) {
  V acc[m][NV];
#pragma GCC unroll 16
  for (int i = 0; i < m; ++i)
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[i][v] = vzero();

  for (int k = 0; k < K; ++k, ++a, b += NR) {
    V bk[NV];
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) bk[v] = vload(b + v * W);
#pragma GCC unroll 16
    for (int i = 0; i < m; ++i) {
      const V ai = vbroadcast(a + static_cast<std::ptrdiff_t>(i) * lda);
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[i][v] = vfma(ai, bk[v], acc[i][v]);
    }
  }

  if (n == NR) {
#pragma GCC unroll 16
    for (int i = 0; i < m; ++i)
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) {
        float* ci = c + static_cast<std::ptrdiff_t>(i) * ldc + v * W;
        V r = acc[i][v];
        if (bias) r = vadd(r, vload(bias + v * W));
        if (e.accumulate) r = vadd(vload(ci), r);
        if (e.relu) r = vmax(r, vzero());
        vstore(ci, r);
      }
    return;
  }
  // The edge: through a buffer. Every acc[i][v] above and here has constant indices once the
  // loops unroll, so the accumulators stay in registers (a loop over a runtime i here would
  // make the compiler keep acc in memory, and store it on every step of the K loop).
  float t[m][NR];
#pragma GCC unroll 16
  for (int i = 0; i < m; ++i)
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) vstore(t[i] + v * W, acc[i][v]);
  for (int i = 0; i < m; ++i) {
    float* ci = c + static_cast<std::ptrdiff_t>(i) * ldc;
    for (int j = 0; j < n; ++j) {
      float r = t[i][j];
      if (bias) r += bias[j];
      if (e.accumulate) r = ci[j] + r;
      if (e.relu) r = std::max(r, 0.0f);
      ci[j] = r;
    }
  }
}

using TileFn = void (*)(int, const float*, int, const float*, float*, int, int, const float*, const Epilogue&);
template <int... I>
constexpr std::array<TileFn, sizeof...(I)> tiles_of(std::integer_sequence<int, I...>) {
  return {&tile<I + 1>...};
}
constexpr std::array<TileFn, MR> kTiles = tiles_of(std::make_integer_sequence<int, MR>{});  // [m − 1]

}  // namespace

int panel_width() { return NR; }
const char* isa() { return kIsa; }

std::size_t packed_size(int K, int N) {
  const std::size_t panels = static_cast<std::size_t>((N + NR - 1) / NR);
  return panels * static_cast<std::size_t>(K) * NR;
}

void pack(const float* src, std::ptrdiff_t row_stride, std::ptrdiff_t col_stride, int K, int N, float* packed) {
  for (int n0 = 0; n0 < N; n0 += NR)
    for (int k = 0; k < K; ++k, packed += NR)
      for (int j = 0; j < NR; ++j)
        packed[j] = n0 + j < N ? src[k * row_stride + (n0 + j) * col_stride] : 0.0f;
}

void gemm(int M, int N, int K, const float* A, int lda, const float* packed_B, float* C, int ldc,
          const Epilogue& epilogue, int threads) {
  if (M < 1 || N < 1) return;
  // Row blocks of near-equal height, at most MR: 41 rows run as 11 + 10 + 10 + 10 rather than
  // 12 + 12 + 12 + 5, every tile near full. Block b is rows r(b) .. r(b + 1) − 1.
  const int blocks = (M + MR - 1) / MR;
  auto row = [&](int b) { return static_cast<int>(static_cast<long long>(b) * M / blocks); };
  // Panel by panel of B: a panel (K·NR floats, 16 KiB at K = 128) comes from memory once and
  // serves every row block from the L1 cache.
  const int panels = (N + NR - 1) / NR;
  auto run_panel = [&](int p) {
    const float* b = packed_B + static_cast<std::ptrdiff_t>(p) * K * NR;
    const float* bias = epilogue.bias ? epilogue.bias + p * NR : nullptr;
    const int n = std::min(NR, N - p * NR);
    for (int blk = 0; blk < blocks; ++blk) {
      const int r0 = row(blk), m = row(blk + 1) - r0;
      kTiles[static_cast<std::size_t>(m - 1)](K, A + static_cast<std::ptrdiff_t>(r0) * lda, lda, b,
                                              C + static_cast<std::ptrdiff_t>(r0) * ldc + p * NR, ldc, n, bias,
                                              epilogue);
    }
  };
#ifdef _OPENMP
  if (threads > 1 && panels > 1) {
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int p = 0; p < panels; ++p) run_panel(p);
    return;
  }
#else
  (void)threads;
#endif
  for (int p = 0; p < panels; ++p) run_panel(p);
}

void layer_norm(const float* x, int ldx, int rows, int n, const float* gain, const float* bias, float eps,
                float* y, int ldy) {
  const float inv_n = 1.0f / static_cast<float>(n);
  for (int r = 0; r < rows; ++r, x += ldx, y += ldy) {
    V s = vzero();
    int j = 0;
    for (; j + W <= n; j += W) s = vadd(s, vload(x + j));
    float sum = vsum(s);
    for (; j < n; ++j) sum += x[j];
    const float mean = sum * inv_n;

    const V vm = vset1(mean);
    s = vzero();
    for (j = 0; j + W <= n; j += W) {
      const V d = vsub(vload(x + j), vm);
      s = vfma(d, d, s);
    }
    float var = vsum(s);
    for (; j < n; ++j) var += (x[j] - mean) * (x[j] - mean);
    const float scale = 1.0f / std::sqrt(var * inv_n + eps);  // biased variance, as PyTorch

    const V vs = vset1(scale);
    for (j = 0; j + W <= n; j += W)
      vstore(y + j, vadd(vmul(vmul(vsub(vload(x + j), vm), vs), vload(gain + j)), vload(bias + j)));
    for (; j < n; ++j) y[j] = (x[j] - mean) * scale * gain[j] + bias[j];
  }
}

void relative_softmax(float* logits, int ld_logits, const float* qr, int ld_qr, int offset, int T) {
  for (int i = 0; i < T; ++i) {
    float* row = logits + static_cast<std::ptrdiff_t>(i) * ld_logits;
    const float* rel = qr + static_cast<std::ptrdiff_t>(i) * ld_qr + offset - i;
    // Add the relative term and find the row's largest logit.
    V top = vset1(-std::numeric_limits<float>::infinity());
    int j = 0;
    for (; j + W <= T; j += W) {
      const V l = vadd(vload(row + j), vload(rel + j));
      vstore(row + j, l);
      top = vmax(top, l);
    }
    float mx = vhmax(top);
    for (; j < T; ++j) mx = std::max(mx, row[j] += rel[j]);
    // e^(l − max) and its sum; the last partial vector goes through a buffer.
    const V vmx = vset1(mx);
    V s = vzero();
    for (j = 0; j + W <= T; j += W) {
      const V e = vexp(vsub(vload(row + j), vmx));
      vstore(row + j, e);
      s = vadd(s, e);
    }
    float sum = vsum(s);
    if (j < T) {
      float tail[W] = {};
      for (int t = 0; j + t < T; ++t) tail[t] = row[j + t];
      vstore(tail, vexp(vsub(vload(tail), vmx)));
      for (int t = 0; j + t < T; ++t) sum += (row[j + t] = tail[t]);
    }
    const float inv = 1.0f / sum;
    const V vinv = vset1(inv);
    for (j = 0; j + W <= T; j += W) vstore(row + j, vmul(vload(row + j), vinv));
    for (; j < T; ++j) row[j] *= inv;
  }
}

}  // namespace silk::kernel
