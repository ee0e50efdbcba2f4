/* The AVX2 + FMA path of the hot primitives (x86 without AVX-512 VNNI).
 * Compiled in only where the compiler targets AVX2 and FMA and
 * ARMLOOP_NN_PORTABLE is not defined (nn_kernels.h).
 *
 * Matrix-vector products: 8 rows per tile, one 256-bit accumulator per row,
 * a horizontal-add reduction to the 8 row sums. int8: both operands are
 * sign-extended to int16 and multiplied pairwise into int32 (vpmaddwd):
 * exact, like every other step, so the sums equal the portable ones.
 * Float exp/tanh: the Cephes polynomials of the AVX-512 path on 8 lanes.
 */
#include "nn_kernels.h"

#ifdef ARMLOOP_NN_HAVE_AVX2

#include <immintrin.h>
#include <string.h>

#include "nn_activation.h"
#include "nn_fixed.h"

#define AL_INLINE static inline __attribute__((always_inline))

/* Lane masks for a tail of t < 8 floats: maskload reads lanes whose top bit is set. */
AL_INLINE __m256i tail_mask8(size_t t) {
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_cmpgt_epi32(_mm256_set1_epi32((int)t), lanes);
}

AL_INLINE __m256 hsum8_ps(const __m256* v) {
  const __m256 t0 = _mm256_hadd_ps(v[0], v[1]);
  const __m256 t1 = _mm256_hadd_ps(v[2], v[3]);
  const __m256 t2 = _mm256_hadd_ps(v[4], v[5]);
  const __m256 t3 = _mm256_hadd_ps(v[6], v[7]);
  const __m256 u0 = _mm256_hadd_ps(t0, t1);
  const __m256 u1 = _mm256_hadd_ps(t2, t3);
  return _mm256_add_ps(_mm256_permute2f128_ps(u0, u1, 0x20), _mm256_permute2f128_ps(u0, u1, 0x31));
}

AL_INLINE __m256i hsum8_epi32(const __m256i* v) {
  const __m256i t0 = _mm256_hadd_epi32(v[0], v[1]);
  const __m256i t1 = _mm256_hadd_epi32(v[2], v[3]);
  const __m256i t2 = _mm256_hadd_epi32(v[4], v[5]);
  const __m256i t3 = _mm256_hadd_epi32(v[6], v[7]);
  const __m256i u0 = _mm256_hadd_epi32(t0, t1);
  const __m256i u1 = _mm256_hadd_epi32(t2, t3);
  return _mm256_add_epi32(_mm256_permute2x128_si256(u0, u1, 0x20), _mm256_permute2x128_si256(u0, u1, 0x31));
}

/* ---- float32 ------------------------------------------------------------ */

/* 8 rows (rows past `last` repeat row `last`). */
AL_INLINE __m256 tile_f32(const float* w, size_t n, int last, const float* x, size_t nv, size_t nt) {
  __m256 acc[8];
  size_t off[8];
  size_t k;
  int i;
  for (i = 0; i < 8; ++i) {
    acc[i] = _mm256_setzero_ps();
    off[i] = (size_t)(i < last ? i : last) * n;
  }
  for (k = 0; k < nv; k += 8) {
    const __m256 xv = _mm256_loadu_ps(x + k);
    for (i = 0; i < 8; ++i) acc[i] = _mm256_fmadd_ps(_mm256_loadu_ps(w + off[i] + k), xv, acc[i]);
  }
  if (nt) {
    const __m256i m = tail_mask8(nt);
    const __m256 xv = _mm256_maskload_ps(x + k, m);
    for (i = 0; i < 8; ++i) acc[i] = _mm256_fmadd_ps(_mm256_maskload_ps(w + off[i] + k, m), xv, acc[i]);
  }
  return hsum8_ps(acc);
}

static void mv_f32_avx2(const float* w, int32_t rows, int32_t cols, const float* x, const float* add, float* y) {
  const size_t n = (size_t)cols;
  const size_t nv = n & ~(size_t)7;
  const size_t nt = n & 7;
  int32_t r = 0;
  for (; r + 8 <= rows; r += 8) {
    __m256 s = tile_f32(w + (size_t)r * n, n, 7, x, nv, nt);
    if (add != NULL) s = _mm256_add_ps(_mm256_loadu_ps(add + r), s);
    _mm256_storeu_ps(y + r, s);
  }
  if (r < rows) {
    const int nr = (int)(rows - r);
    const __m256i m = tail_mask8((size_t)nr);
    __m256 s = tile_f32(w + (size_t)r * n, n, nr - 1, x, nv, nt);
    if (add != NULL) s = _mm256_add_ps(_mm256_maskload_ps(add + r, m), s);
    _mm256_maskstore_ps(y + r, m, s);
  }
}

/* ---- int8 x int8 -> int32 ----------------------------------------------- */

/* 8 rows (rows past `last` repeat row `last`). The nt < 16 tail columns go
 * as one more 16-byte chunk against a zero-padded copy of x's tail: the
 * bytes past a row's end are the next row's (or, at the matrix's very end,
 * a zero-padded copy) and meet zeros of x. */
AL_INLINE __m256i tile_s8(const int8_t* w, size_t n, int last, const int8_t* x, size_t nv, size_t nt,
                          const int8_t* xt, const int8_t* end) {
  __m256i acc[8];
  size_t off[8];
  size_t k;
  int i;
  for (i = 0; i < 8; ++i) {
    acc[i] = _mm256_setzero_si256();
    off[i] = (size_t)(i < last ? i : last) * n;
  }
  for (k = 0; k < nv; k += 16) {
    const __m256i xv = _mm256_cvtepi8_epi16(_mm_loadu_si128((const __m128i*)(const void*)(x + k)));
    for (i = 0; i < 8; ++i) {
      const __m256i wv = _mm256_cvtepi8_epi16(_mm_loadu_si128((const __m128i*)(const void*)(w + off[i] + k)));
      acc[i] = _mm256_add_epi32(acc[i], _mm256_madd_epi16(wv, xv));
    }
  }
  if (nt) {
    const __m256i xv = _mm256_cvtepi8_epi16(_mm_loadu_si128((const __m128i*)(const void*)xt));
    for (i = 0; i < 8; ++i) {
      const int8_t* p = w + off[i] + k;
      __m128i raw;
      if ((size_t)(end - p) >= 16) {
        raw = _mm_loadu_si128((const __m128i*)(const void*)p);
      } else {
        int8_t buf[16] = {0};
        memcpy(buf, p, nt);
        raw = _mm_loadu_si128((const __m128i*)(const void*)buf);
      }
      acc[i] = _mm256_add_epi32(acc[i], _mm256_madd_epi16(_mm256_cvtepi8_epi16(raw), xv));
    }
  }
  return hsum8_epi32(acc);
}

static void mv_s8_avx2(const int8_t* w, int32_t rows, int32_t cols, const int8_t* x, const int32_t* add,
                       int32_t* y) {
  const size_t n = (size_t)cols;
  const size_t nv = n & ~(size_t)15;
  const size_t nt = n & 15;
  const int8_t* end = w + (size_t)rows * n;
  int8_t xt[16] = {0};
  int32_t r = 0;
  memcpy(xt, x + nv, nt);
  for (; r + 8 <= rows; r += 8) {
    __m256i s = tile_s8(w + (size_t)r * n, n, 7, x, nv, nt, xt, end);
    if (add != NULL) s = _mm256_add_epi32(_mm256_loadu_si256((const __m256i*)(const void*)(add + r)), s);
    _mm256_storeu_si256((__m256i*)(void*)(y + r), s);
  }
  if (r < rows) {
    const int nr = (int)(rows - r);
    int32_t t[8];
    int i;
    _mm256_storeu_si256((__m256i*)(void*)t, tile_s8(w + (size_t)r * n, n, nr - 1, x, nv, nt, xt, end));
    for (i = 0; i < nr; ++i) y[r + i] = add != NULL ? add[r + i] + t[i] : t[i];
  }
}

/* ---- float activations (Cephes, 8 lanes) -------------------------------- */

AL_INLINE __m256 exp_ps(__m256 x) {
  __m256 fx, r, p, scale;
  /* [-87, 88]: 2^fx stays a normal float for the exponent-field trick */
  x = _mm256_min_ps(_mm256_max_ps(x, _mm256_set1_ps(-87.0f)), _mm256_set1_ps(88.0f));
  fx = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                       _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  r = _mm256_fnmadd_ps(fx, _mm256_set1_ps(0.693359375f), x);
  r = _mm256_fnmadd_ps(fx, _mm256_set1_ps(-2.12194440e-4f), r);
  p = _mm256_set1_ps(1.9875691500e-4f);
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.3981999507e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(8.3334519073e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(4.1665795894e-2f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.6666665459e-1f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(5.0000001201e-1f));
  p = _mm256_fmadd_ps(p, _mm256_mul_ps(r, r), _mm256_add_ps(r, _mm256_set1_ps(1.0f)));
  scale = _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(fx), _mm256_set1_epi32(127)), 23));
  return _mm256_mul_ps(p, scale);
}

AL_INLINE __m256 sigmoid_ps(__m256 v) {
  const __m256 one = _mm256_set1_ps(1.0f);
  return _mm256_div_ps(one, _mm256_add_ps(one, exp_ps(_mm256_sub_ps(_mm256_setzero_ps(), v))));
}

AL_INLINE __m256 tanh_ps(__m256 v) {
  const __m256 sign_bit = _mm256_set1_ps(-0.0f);
  const __m256 one = _mm256_set1_ps(1.0f);
  const __m256 ax = _mm256_andnot_ps(sign_bit, v);
  const __m256 small = _mm256_cmp_ps(ax, _mm256_set1_ps(0.625f), _CMP_LT_OQ);
  __m256 big = _mm256_sub_ps(one, _mm256_div_ps(_mm256_set1_ps(2.0f), _mm256_add_ps(exp_ps(_mm256_add_ps(ax, ax)), one)));
  const __m256 z = _mm256_mul_ps(v, v);
  __m256 p = _mm256_set1_ps(-5.70498872745e-3f);
  big = _mm256_or_ps(big, _mm256_and_ps(v, sign_bit));
  p = _mm256_fmadd_ps(p, z, _mm256_set1_ps(2.06390887954e-2f));
  p = _mm256_fmadd_ps(p, z, _mm256_set1_ps(-5.37397155531e-2f));
  p = _mm256_fmadd_ps(p, z, _mm256_set1_ps(1.33314422036e-1f));
  p = _mm256_fmadd_ps(p, z, _mm256_set1_ps(-3.33332819422e-1f));
  p = _mm256_fmadd_ps(_mm256_mul_ps(p, z), v, v);
  return _mm256_blendv_ps(big, p, small);
}

static void sigmoid_f32_avx2(const float* in, float* out, int32_t n) {
  int32_t i = 0;
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(out + i, sigmoid_ps(_mm256_loadu_ps(in + i)));
  if (i < n) {
    const __m256i m = tail_mask8((size_t)(n - i));
    _mm256_maskstore_ps(out + i, m, sigmoid_ps(_mm256_maskload_ps(in + i, m)));
  }
}

static void tanh_f32_avx2(const float* in, float* out, int32_t n) {
  int32_t i = 0;
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(out + i, tanh_ps(_mm256_loadu_ps(in + i)));
  if (i < n) {
    const __m256i m = tail_mask8((size_t)(n - i));
    _mm256_maskstore_ps(out + i, m, tanh_ps(_mm256_maskload_ps(in + i, m)));
  }
}

/* ---- Q4.11 -> Q0.15 table interpolation, 8 lanes ------------------------ */

AL_INLINE __m256i interp_q15(const int16_t* table, __m256i v) {
  const __m256i u = _mm256_add_epi32(v, _mm256_set1_epi32(32768));
  const __m256i i = _mm256_srli_epi32(u, 7);
  const __m256i f = _mm256_and_si256(u, _mm256_set1_epi32(127));
  const __m256i pair = _mm256_i32gather_epi32((const int*)(const void*)table, i, 2); /* T[i] | T[i+1] << 16 */
  const __m256i t0 = _mm256_srai_epi32(_mm256_slli_epi32(pair, 16), 16);
  const __m256i t1 = _mm256_srai_epi32(pair, 16);
  const __m256i d = _mm256_mullo_epi32(_mm256_sub_epi32(t1, t0), f);
  return _mm256_add_epi32(t0, _mm256_srai_epi32(_mm256_add_epi32(d, _mm256_set1_epi32(64)), 7));
}

static void interp_q15_array(const int16_t* table, const int16_t* in, int16_t* out, int32_t n,
                             int16_t (*scalar)(int16_t)) {
  int32_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256i v = _mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i*)(const void*)(in + i)));
    const __m256i y = interp_q15(table, v); /* every lane fits int16: the packing never saturates */
    const __m256i packed = _mm256_permute4x64_epi64(_mm256_packs_epi32(y, y), 0x08);
    _mm_storeu_si128((__m128i*)(void*)(out + i), _mm256_castsi256_si128(packed));
  }
  for (; i < n; ++i) out[i] = scalar(in[i]);
}

static void sigmoid_q15_avx2(const int16_t* in, int16_t* out, int32_t n) {
  interp_q15_array(armloop_nn_sigmoid_table, in, out, n, armloop_nn_sigmoid_q15);
}

static void tanh_q15_avx2(const int16_t* in, int16_t* out, int32_t n) {
  interp_q15_array(armloop_nn_tanh_table, in, out, n, armloop_nn_tanh_q15);
}

const armloop_nn_kernels armloop_nn_kernels_avx2 = {
    "avx2",           mv_f32_avx2,    mv_s8_avx2, sigmoid_f32_avx2, tanh_f32_avx2, sigmoid_q15_avx2,
    tanh_q15_avx2,  armloop_nn_requant2_sat16_portable, armloop_nn_gru_n_sat16_portable,
};

#else
typedef int armloop_nn_avx2_not_built;
#endif
