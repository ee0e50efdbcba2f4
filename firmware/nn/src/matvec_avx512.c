/* The AVX-512 path (F + BW + VNNI; VBMI2 optional) of the hot primitives.
 * Compiled in only where the compiler targets those instruction sets and
 * ARMLOOP_NN_PORTABLE is not defined (nn_kernels.h).
 *
 * Matrix-vector products: 16 rows per tile, one 512-bit accumulator per row
 * over the row-major weights, then one transpose-and-add reduction gives the
 * 16 row sums in a single register (about 3 operations a row).
 *
 * int8: vpdpbusd multiplies unsigned by signed bytes. With w' = w ^ 0x80 =
 * w + 128 (as an unsigned byte), sum_k w'[k] x[k] = sum_k w[k] x[k] +
 * 128 * sum_k x[k]: the second term is subtracted once per call. Every step
 * is exact int32 arithmetic (no saturating instruction), so the sums equal
 * the portable ones bit for bit.
 *
 * float: FMA per lane, so the summation order differs from the portable
 * path (last-bit differences, allowed for f32); exp and tanh are vector
 * polynomials (Cephes expf / tanhf), within a few ulp of libm.
 */
#include "nn_kernels.h"

#ifdef ARMLOOP_NN_HAVE_AVX512VNNI

#include <immintrin.h>
#include <string.h>

#include "nn_activation.h"
#include "nn_fixed.h"

#define AL_INLINE static inline __attribute__((always_inline))

/* ---- reductions: v[i] (16 lanes each) -> lane i = sum of v[i]'s lanes --- */

/* a[i] (i < 8) holds label i in its low 256 bits and label i + 8 in its
 * high 256 bits; returns lane L = sum of label L's eight floats. */
AL_INLINE __m512 hsum_halves_ps(const __m512* a) {
  __m512 b[4], t0, t1, s;
  int i;
  for (i = 0; i < 4; ++i) /* 128-bit lanes: labels i, i + 8, i + 4, i + 12 */
    b[i] = _mm512_add_ps(_mm512_shuffle_f32x4(a[i], a[i + 4], _MM_SHUFFLE(2, 0, 2, 0)),
                         _mm512_shuffle_f32x4(a[i], a[i + 4], _MM_SHUFFLE(3, 1, 3, 1)));
  t0 = _mm512_add_ps(_mm512_unpacklo_ps(b[0], b[1]), _mm512_unpackhi_ps(b[0], b[1]));
  t1 = _mm512_add_ps(_mm512_unpacklo_ps(b[2], b[3]), _mm512_unpackhi_ps(b[2], b[3]));
  s = _mm512_add_ps(_mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0)), _mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2)));
  /* lanes now hold labels 0-3, 8-11, 4-7, 12-15 */
  return _mm512_shuffle_f32x4(s, s, _MM_SHUFFLE(3, 1, 2, 0));
}

AL_INLINE __m512 hsum16_ps(const __m512* v) {
  __m512 a[8];
  int i;
  for (i = 0; i < 8; ++i) /* 256-bit half 0: row i, half 1: row i + 8 */
    a[i] = _mm512_add_ps(_mm512_shuffle_f32x4(v[i], v[i + 8], _MM_SHUFFLE(1, 0, 1, 0)),
                         _mm512_shuffle_f32x4(v[i], v[i + 8], _MM_SHUFFLE(3, 2, 3, 2)));
  return hsum_halves_ps(a);
}

/* The same shuffles on int32 lanes (bit moves only), with integer adds. */
#define PS(v) _mm512_castsi512_ps(v)
#define SI(v) _mm512_castps_si512(v)
AL_INLINE __m512i hsum16_epi32(const __m512i* v) {
  __m512i a[8], b[4], t0, t1, s;
  int i;
  for (i = 0; i < 8; ++i)
    a[i] = _mm512_add_epi32(SI(_mm512_shuffle_f32x4(PS(v[i]), PS(v[i + 8]), _MM_SHUFFLE(1, 0, 1, 0))),
                            SI(_mm512_shuffle_f32x4(PS(v[i]), PS(v[i + 8]), _MM_SHUFFLE(3, 2, 3, 2))));
  for (i = 0; i < 4; ++i)
    b[i] = _mm512_add_epi32(SI(_mm512_shuffle_f32x4(PS(a[i]), PS(a[i + 4]), _MM_SHUFFLE(2, 0, 2, 0))),
                            SI(_mm512_shuffle_f32x4(PS(a[i]), PS(a[i + 4]), _MM_SHUFFLE(3, 1, 3, 1))));
  t0 = _mm512_add_epi32(_mm512_unpacklo_epi32(b[0], b[1]), _mm512_unpackhi_epi32(b[0], b[1]));
  t1 = _mm512_add_epi32(_mm512_unpacklo_epi32(b[2], b[3]), _mm512_unpackhi_epi32(b[2], b[3]));
  s = _mm512_add_epi32(SI(_mm512_shuffle_ps(PS(t0), PS(t1), _MM_SHUFFLE(1, 0, 1, 0))),
                       SI(_mm512_shuffle_ps(PS(t0), PS(t1), _MM_SHUFFLE(3, 2, 3, 2))));
  return _mm512_shuffle_i32x4(s, s, _MM_SHUFFLE(3, 1, 2, 0));
}

/* ---- float32 matrix-vector ---------------------------------------------- */

/* 16 rows from w (rows past `last` repeat row `last`: a short final tile
 * reads only valid memory and its extra lanes are not stored). */
AL_INLINE __m512 tile_f32(const float* w, size_t n, int last, const float* x, size_t nv, __mmask16 tail) {
  __m512 acc[16];
  size_t off[16];
  size_t k;
  int i;
  for (i = 0; i < 16; ++i) {
    acc[i] = _mm512_setzero_ps();
    off[i] = (size_t)(i < last ? i : last) * n;
  }
  for (k = 0; k < nv; k += 16) {
    const __m512 xv = _mm512_loadu_ps(x + k);
    for (i = 0; i < 16; ++i) acc[i] = _mm512_fmadd_ps(_mm512_loadu_ps(w + off[i] + k), xv, acc[i]);
  }
  if (tail) {
    const __m512 xv = _mm512_maskz_loadu_ps(tail, x + k);
    for (i = 0; i < 16; ++i) acc[i] = _mm512_fmadd_ps(_mm512_maskz_loadu_ps(tail, w + off[i] + k), xv, acc[i]);
  }
  return hsum16_ps(acc);
}

/* Rows [r, rows) by 16-row tiles of unaligned loads. */
static void mv_f32_unaligned(const float* w, int32_t r, int32_t rows, size_t n, const float* x, const float* add,
                             float* y) {
  const size_t nv = n & ~(size_t)15;
  const __mmask16 tail = (__mmask16)((1u << (n & 15)) - 1u);
  for (; r + 16 <= rows; r += 16) {
    __m512 s = tile_f32(w + (size_t)r * n, n, 15, x, nv, tail);
    if (add != NULL) s = _mm512_add_ps(_mm512_loadu_ps(add + r), s);
    _mm512_storeu_ps(y + r, s);
  }
  if (r < rows) {
    const int nr = (int)(rows - r);
    const __mmask16 m = (__mmask16)((1u << nr) - 1u);
    __m512 s = tile_f32(w + (size_t)r * n, n, nr - 1, x, nv, tail);
    if (add != NULL) s = _mm512_add_ps(_mm512_maskz_loadu_ps(m, add + r), s);
    _mm512_mask_storeu_ps(y + r, m, s);
  }
}

static size_t gcd_size(size_t a, size_t b) {
  while (b != 0) {
    const size_t t = a % b;
    a = b;
    b = t;
  }
  return a;
}

/* Line-aligned tiles. Row r starts at float m_r = (m_0 + r n) mod 16 of its
 * 64-byte line, periodic in r with period P = 16 / gcd(n mod 16, 16). A tile
 * takes the 16 rows r0 + q + P i (one offset m_q), loads them from aligned
 * addresses (masked at both ends of the row) and multiplies by a copy of x
 * shifted by m_q: no load splits a cache line (a split costs ~30% on the
 * paper's 200-wide rows, whose starts alternate between two offsets).
 * Returns how many leading rows were done (a multiple of 16 P, maybe 0). */
#define XS_F32 2048 /* floats of shifted x copies on the stack (8 KiB) */
static int32_t mv_f32_aligned(const float* w, int32_t rows, size_t n, const float* x, const float* add, float* y) {
  float xs[XS_F32] __attribute__((aligned(64)));
  const uintptr_t base = (uintptr_t)(const void*)w;
  const size_t P = 16 / gcd_size((n & 15) != 0 ? (n & 15) : 16, 16);
  const size_t L = (n + 15 + 15) & ~(size_t)15; /* >= round_up(m + n, 16) for any m < 16 */
  const size_t stride = P * n;                  /* a multiple of 16 floats */
  const __m512i lanes = _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                           _mm512_set1_epi32((int)P));
  const int32_t block = (int32_t)(16 * P);
  int32_t r0;
  size_t q;
  /* n > 16: every row spans at least two chunks (a first and a last) */
  if ((base & 3u) != 0 || n <= 16 || P * L > XS_F32 || rows < block) return 0;
  for (q = 0; q < P; ++q) {
    const size_t m = ((base >> 2) + q * n) & 15;
    memset(xs + q * L, 0, L * sizeof(float));
    memcpy(xs + q * L + m, x, n * sizeof(float));
  }
  for (r0 = 0; r0 + block <= rows; r0 += block) {
    for (q = 0; q < P; ++q) {
      const size_t m = ((base >> 2) + q * n) & 15;
      const size_t chunks = (m + n + 15) / 16; /* >= 2 as n > 16 */
      const size_t last_n = m + n - 16 * (chunks - 1);
      const __mmask16 first = (__mmask16)(0xFFFFu << m);
      const __mmask16 last = (__mmask16)(last_n == 16 ? 0xFFFFu : (1u << last_n) - 1u);
      /* the row's first line (through an integer: it may start before w) */
      const float* wa = (const float*)(uintptr_t)((uintptr_t)(const void*)(w + ((size_t)r0 + q) * n) & ~(uintptr_t)63);
      const float* xq = xs + q * L;
      __m512 acc[16], s;
      size_t c;
      int i;
      {
        const __m512 xv = _mm512_load_ps(xq);
        for (i = 0; i < 16; ++i) acc[i] = _mm512_mul_ps(_mm512_maskz_load_ps(first, wa + (size_t)i * stride), xv);
      }
      for (c = 1; c + 1 < chunks; ++c) {
        const __m512 xv = _mm512_load_ps(xq + 16 * c);
        for (i = 0; i < 16; ++i)
          acc[i] = _mm512_fmadd_ps(_mm512_load_ps(wa + (size_t)i * stride + 16 * c), xv, acc[i]);
      }
      {
        const __m512 xv = _mm512_load_ps(xq + 16 * c);
        for (i = 0; i < 16; ++i)
          acc[i] = _mm512_fmadd_ps(_mm512_maskz_load_ps(last, wa + (size_t)i * stride + 16 * c), xv, acc[i]);
      }
      s = hsum16_ps(acc);
      if (P == 1) {
        if (add != NULL) s = _mm512_add_ps(_mm512_loadu_ps(add + r0), s);
        _mm512_storeu_ps(y + r0, s);
      } else {
        if (add != NULL) s = _mm512_add_ps(_mm512_i32gather_ps(lanes, add + r0 + q, 4), s);
        _mm512_i32scatter_ps(y + r0 + q, lanes, s, 4);
      }
    }
  }
  return r0;
}

/* cols <= 8: two rows per register (one 8-float half each) by an expanding
 * load; a 16-row tile costs 8 loads, 8 multiplies and half a reduction. */
static void mv_f32_narrow(const float* w, int32_t rows, size_t n, const float* x, const float* add, float* y) {
  const __mmask16 one = (__mmask16)((1u << n) - 1u);
  const __mmask16 two = (__mmask16)(one | (one << 8));
  const __m512 x8 = _mm512_maskz_loadu_ps(one, x);
  const __m512 xb = _mm512_shuffle_f32x4(x8, x8, _MM_SHUFFLE(1, 0, 1, 0)); /* x in both halves */
  /* hsum_halves gives labels: label j = row 2 j, label j + 8 = row 2 j + 1 */
  const __m512i order = _mm512_setr_epi32(0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15);
  int32_t r;
  for (r = 0; r < rows; r += 16) {
    const int nr = rows - r < 16 ? (int)(rows - r) : 16;
    const float* wr = w + (size_t)r * n;
    __m512 p[8], s;
    int j;
    for (j = 0; j < 8; ++j) {
      const int left = nr - 2 * j;
      p[j] = left >= 2   ? _mm512_mul_ps(_mm512_maskz_expandloadu_ps(two, wr + (size_t)(2 * j) * n), xb)
             : left == 1 ? _mm512_mul_ps(_mm512_maskz_expandloadu_ps(one, wr + (size_t)(2 * j) * n), xb)
                         : _mm512_setzero_ps();
    }
    s = _mm512_permutexvar_ps(order, hsum_halves_ps(p));
    if (nr == 16) {
      if (add != NULL) s = _mm512_add_ps(_mm512_loadu_ps(add + r), s);
      _mm512_storeu_ps(y + r, s);
    } else {
      const __mmask16 m = (__mmask16)((1u << nr) - 1u);
      if (add != NULL) s = _mm512_add_ps(_mm512_maskz_loadu_ps(m, add + r), s);
      _mm512_mask_storeu_ps(y + r, m, s);
    }
  }
}

static void mv_f32_avx512(const float* w, int32_t rows, int32_t cols, const float* x, const float* add, float* y) {
  const size_t n = (size_t)cols;
  if (n <= 8) {
    mv_f32_narrow(w, rows, n, x, add, y);
    return;
  }
  mv_f32_unaligned(w, mv_f32_aligned(w, rows, n, x, add, y), rows, n, x, add, y);
}

/* ---- int8 x int8 -> int32 matrix-vector --------------------------------- */

AL_INLINE __m512i tile_s8(const int8_t* w, size_t n, int last, const int8_t* x, size_t nv, __mmask64 tail) {
  const __m512i flip = _mm512_set1_epi8((char)0x80);
  __m512i acc[16];
  size_t off[16];
  size_t k;
  int i;
  for (i = 0; i < 16; ++i) {
    acc[i] = _mm512_setzero_si512();
    off[i] = (size_t)(i < last ? i : last) * n;
  }
  for (k = 0; k < nv; k += 64) {
    const __m512i xv = _mm512_loadu_si512((const void*)(x + k));
    for (i = 0; i < 16; ++i)
      acc[i] = _mm512_dpbusd_epi32(acc[i], _mm512_xor_si512(_mm512_loadu_si512((const void*)(w + off[i] + k)), flip),
                                   xv);
  }
  if (tail) {
    const __m512i xv = _mm512_maskz_loadu_epi8(tail, x + k); /* zero past the end: those products vanish */
    for (i = 0; i < 16; ++i)
      acc[i] = _mm512_dpbusd_epi32(acc[i], _mm512_xor_si512(_mm512_maskz_loadu_epi8(tail, w + off[i] + k), flip), xv);
  }
  return hsum16_epi32(acc);
}

/* 128 * sum_k x[k], the offset the unsigned weights add (exact in int32). */
static int32_t x_offset_s8(const int8_t* x, size_t n) {
  const __m512i ones = _mm512_set1_epi8(1);
  __m512i acc = _mm512_setzero_si512();
  size_t k = 0;
  for (; k + 64 <= n; k += 64) acc = _mm512_dpbusd_epi32(acc, ones, _mm512_loadu_si512((const void*)(x + k)));
  if (k < n) acc = _mm512_dpbusd_epi32(acc, ones, _mm512_maskz_loadu_epi8((((__mmask64)1) << (n - k)) - 1u, x + k));
  return 128 * _mm512_reduce_add_epi32(acc);
}

#if defined(__AVX512VBMI2__)
/* cols <= 8: eight rows per register (one 8-byte slot each) by an expanding
 * load, so a 16-row tile costs two multiply-adds and one pair sum. */
static void mv_s8_narrow(const int8_t* w, int32_t rows, int32_t cols, const int8_t* x, const int32_t* add,
                         int32_t* y, __m512i off) {
  const size_t n = (size_t)cols;
  const __m512i flip = _mm512_set1_epi8((char)0x80);
  const __mmask64 slots = (__mmask64)0x0101010101010101ull * ((((__mmask64)1) << n) - 1u);
  uint64_t xp = 0;
  __m512i xb;
  const __m512i even = _mm512_set_epi32(30, 28, 26, 24, 22, 20, 18, 16, 14, 12, 10, 8, 6, 4, 2, 0);
  const __m512i odd = _mm512_set_epi32(31, 29, 27, 25, 23, 21, 19, 17, 15, 13, 11, 9, 7, 5, 3, 1);
  int32_t r = 0;
  memcpy(&xp, x, n); /* x[0..n) in each 8-byte slot, zero-padded */
  xb = _mm512_set1_epi64((long long)xp);
  for (; r < rows; r += 16) {
    const int nr = rows - r < 16 ? (int)(rows - r) : 16;
    const int n0 = nr < 8 ? nr : 8;
    const int n1 = nr - n0;
    const __mmask64 m0 = n0 == 8 ? slots : (slots & ((((__mmask64)1) << (8 * n0)) - 1u));
    const __mmask64 m1 = n1 == 8 ? slots : (slots & ((((__mmask64)1) << (8 * n1)) - 1u));
    const int8_t* wr = w + (size_t)r * n;
    const __m512i v0 = _mm512_maskz_expandloadu_epi8(m0, wr);
    const __m512i v1 = _mm512_maskz_expandloadu_epi8(m1, wr + (size_t)n0 * n);
    const __m512i d0 = _mm512_dpbusd_epi32(_mm512_setzero_si512(), _mm512_xor_si512(v0, flip), xb);
    const __m512i d1 = _mm512_dpbusd_epi32(_mm512_setzero_si512(), _mm512_xor_si512(v1, flip), xb);
    __m512i s = _mm512_sub_epi32(
        _mm512_add_epi32(_mm512_permutex2var_epi32(d0, even, d1), _mm512_permutex2var_epi32(d0, odd, d1)), off);
    const __mmask16 m = (__mmask16)((1u << nr) - 1u);
    if (add != NULL) s = _mm512_add_epi32(_mm512_maskz_loadu_epi32(m, add + r), s);
    _mm512_mask_storeu_epi32(y + r, m, s);
  }
}
#endif

/* Rows [r, rows) by 16-row tiles of unaligned loads. */
static void mv_s8_unaligned(const int8_t* w, int32_t r, int32_t rows, size_t n, const int8_t* x, const int32_t* add,
                            int32_t* y, __m512i off) {
  const size_t nv = n & ~(size_t)63;
  const __mmask64 tail = (((__mmask64)1) << (n & 63)) - 1u;
  for (; r + 16 <= rows; r += 16) {
    __m512i s = _mm512_sub_epi32(tile_s8(w + (size_t)r * n, n, 15, x, nv, tail), off);
    if (add != NULL) s = _mm512_add_epi32(_mm512_loadu_si512((const void*)(add + r)), s);
    _mm512_storeu_si512((void*)(y + r), s);
  }
  if (r < rows) {
    const int nr = (int)(rows - r);
    const __mmask16 m = (__mmask16)((1u << nr) - 1u);
    __m512i s = _mm512_sub_epi32(tile_s8(w + (size_t)r * n, n, nr - 1, x, nv, tail), off);
    if (add != NULL) s = _mm512_add_epi32(_mm512_maskz_loadu_epi32(m, add + r), s);
    _mm512_mask_storeu_epi32(y + r, m, s);
  }
}

/* Line-aligned tiles, as mv_f32_aligned with 64 int8 per line: period
 * P = 64 / gcd(n mod 64, 64), 16 rows r0 + q + P i per tile. The masked-off
 * bytes load as 0, flip to 128 and meet a 0 of the shifted x: no effect. */
#define XS_S8 4096 /* bytes of shifted x copies on the stack */
static int32_t mv_s8_aligned(const int8_t* w, int32_t rows, size_t n, const int8_t* x, const int32_t* add,
                             int32_t* y, __m512i off) {
  int8_t xs[XS_S8] __attribute__((aligned(64)));
  const __m512i flip = _mm512_set1_epi8((char)0x80);
  const uintptr_t base = (uintptr_t)(const void*)w;
  const size_t P = 64 / gcd_size((n & 63) != 0 ? (n & 63) : 64, 64);
  const size_t L = (n + 63 + 63) & ~(size_t)63;
  const size_t stride = P * n; /* a multiple of 64 bytes */
  const __m512i lanes = _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                           _mm512_set1_epi32((int)P));
  const int32_t block = (int32_t)(16 * P);
  int32_t r0;
  size_t q;
  /* n > 64: every row spans at least two chunks (a first and a last) */
  if (n <= 64 || P * L > XS_S8 || rows < block) return 0;
  for (q = 0; q < P; ++q) {
    const size_t m = (base + q * n) & 63;
    memset(xs + q * L, 0, L);
    memcpy(xs + q * L + m, x, n);
  }
  for (r0 = 0; r0 + block <= rows; r0 += block) {
    for (q = 0; q < P; ++q) {
      const size_t m = (base + q * n) & 63;
      const size_t chunks = (m + n + 63) / 64; /* >= 2 as n > 64 */
      const size_t last_n = m + n - 64 * (chunks - 1);
      const __mmask64 first = ~(__mmask64)0 << m;
      const __mmask64 last = last_n == 64 ? ~(__mmask64)0 : (((__mmask64)1) << last_n) - 1u;
      const int8_t* wa = (const int8_t*)(uintptr_t)((uintptr_t)(const void*)(w + ((size_t)r0 + q) * n) & ~(uintptr_t)63);
      const int8_t* xq = xs + q * L;
      __m512i acc[16], s;
      size_t c;
      int i;
      {
        const __m512i xv = _mm512_load_si512((const void*)xq);
        for (i = 0; i < 16; ++i)
          acc[i] = _mm512_dpbusd_epi32(_mm512_setzero_si512(),
                                       _mm512_xor_si512(_mm512_maskz_loadu_epi8(first, wa + (size_t)i * stride), flip), xv);
      }
      for (c = 1; c + 1 < chunks; ++c) {
        const __m512i xv = _mm512_load_si512((const void*)(xq + 64 * c));
        for (i = 0; i < 16; ++i)
          acc[i] = _mm512_dpbusd_epi32(
              acc[i], _mm512_xor_si512(_mm512_load_si512((const void*)(wa + (size_t)i * stride + 64 * c)), flip), xv);
      }
      {
        const __m512i xv = _mm512_load_si512((const void*)(xq + 64 * c));
        for (i = 0; i < 16; ++i)
          acc[i] = _mm512_dpbusd_epi32(
              acc[i], _mm512_xor_si512(_mm512_maskz_loadu_epi8(last, wa + (size_t)i * stride + 64 * c), flip), xv);
      }
      s = _mm512_sub_epi32(hsum16_epi32(acc), off);
      if (P == 1) {
        if (add != NULL) s = _mm512_add_epi32(_mm512_loadu_si512((const void*)(add + r0)), s);
        _mm512_storeu_si512((void*)(y + r0), s);
      } else {
        if (add != NULL) s = _mm512_add_epi32(_mm512_i32gather_epi32(lanes, (const void*)(add + r0 + q), 4), s);
        _mm512_i32scatter_epi32((void*)(y + r0 + q), lanes, s, 4);
      }
    }
  }
  return r0;
}

static void mv_s8_avx512(const int8_t* w, int32_t rows, int32_t cols, const int8_t* x, const int32_t* add,
                         int32_t* y) {
  const size_t n = (size_t)cols;
  const __m512i off = _mm512_set1_epi32(x_offset_s8(x, n));
#if defined(__AVX512VBMI2__)
  if (cols <= 8) {
    mv_s8_narrow(w, rows, cols, x, add, y, off);
    return;
  }
#endif
  mv_s8_unaligned(w, mv_s8_aligned(w, rows, n, x, add, y, off), rows, n, x, add, y, off);
}

/* ---- float activations (Cephes expf / tanhf, vectorised) ---------------- */

AL_INLINE __m512 exp_ps(__m512 x) {
  __m512 fx, r, p;
  x = _mm512_min_ps(_mm512_max_ps(x, _mm512_set1_ps(-104.0f)), _mm512_set1_ps(89.0f));
  fx = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                            _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  r = _mm512_fnmadd_ps(fx, _mm512_set1_ps(0.693359375f), x);
  r = _mm512_fnmadd_ps(fx, _mm512_set1_ps(-2.12194440e-4f), r);
  p = _mm512_set1_ps(1.9875691500e-4f);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.3981999507e-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(8.3334519073e-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(4.1665795894e-2f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.6666665459e-1f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(5.0000001201e-1f));
  p = _mm512_fmadd_ps(p, _mm512_mul_ps(r, r), _mm512_add_ps(r, _mm512_set1_ps(1.0f)));
  return _mm512_scalef_ps(p, fx); /* p * 2^fx, overflow to inf and underflow to 0 included */
}

AL_INLINE __m512 sigmoid_ps(__m512 v) {
  const __m512 one = _mm512_set1_ps(1.0f);
  return _mm512_div_ps(one, _mm512_add_ps(one, exp_ps(_mm512_sub_ps(_mm512_setzero_ps(), v))));
}

AL_INLINE __m512 tanh_ps(__m512 v) {
  const __m512i sign_bit = _mm512_set1_epi32((int)0x80000000u);
  const __m512 one = _mm512_set1_ps(1.0f);
  const __m512 ax = _mm512_abs_ps(v);
  const __mmask16 small = _mm512_cmp_ps_mask(ax, _mm512_set1_ps(0.625f), _CMP_LT_OQ);
  /* |v| >= 0.625: 1 - 2 / (exp(2|v|) + 1), with v's sign */
  __m512 big = _mm512_sub_ps(one, _mm512_div_ps(_mm512_set1_ps(2.0f), _mm512_add_ps(exp_ps(_mm512_add_ps(ax, ax)), one)));
  /* |v| < 0.625: odd polynomial */
  const __m512 z = _mm512_mul_ps(v, v);
  __m512 p = _mm512_set1_ps(-5.70498872745e-3f);
  big = PS(_mm512_or_si512(SI(big), _mm512_and_si512(SI(v), sign_bit)));
  p = _mm512_fmadd_ps(p, z, _mm512_set1_ps(2.06390887954e-2f));
  p = _mm512_fmadd_ps(p, z, _mm512_set1_ps(-5.37397155531e-2f));
  p = _mm512_fmadd_ps(p, z, _mm512_set1_ps(1.33314422036e-1f));
  p = _mm512_fmadd_ps(p, z, _mm512_set1_ps(-3.33332819422e-1f));
  p = _mm512_fmadd_ps(_mm512_mul_ps(p, z), v, v);
  return _mm512_mask_blend_ps(small, big, p);
}

static void sigmoid_f32_avx512(const float* in, float* out, int32_t n) {
  int32_t i = 0;
  for (; i + 16 <= n; i += 16) _mm512_storeu_ps(out + i, sigmoid_ps(_mm512_loadu_ps(in + i)));
  if (i < n) {
    const __mmask16 m = (__mmask16)((1u << (n - i)) - 1u);
    _mm512_mask_storeu_ps(out + i, m, sigmoid_ps(_mm512_maskz_loadu_ps(m, in + i)));
  }
}

static void tanh_f32_avx512(const float* in, float* out, int32_t n) {
  int32_t i = 0;
  for (; i + 16 <= n; i += 16) _mm512_storeu_ps(out + i, tanh_ps(_mm512_loadu_ps(in + i)));
  if (i < n) {
    const __mmask16 m = (__mmask16)((1u << (n - i)) - 1u);
    _mm512_mask_storeu_ps(out + i, m, tanh_ps(_mm512_maskz_loadu_ps(m, in + i)));
  }
}

/* ---- Q4.11 -> Q0.15 table interpolation, 16 lanes ----------------------- */

/* One 32-bit gather at byte offset 2 i reads T[i] (low half) and T[i + 1]
 * (high half); i <= 511, so the read ends inside the 513-entry table. */
AL_INLINE __m512i interp_q15(const int16_t* table, __m512i v) {
  const __m512i u = _mm512_add_epi32(v, _mm512_set1_epi32(32768));
  const __m512i i = _mm512_srli_epi32(u, 7);
  const __m512i f = _mm512_and_si512(u, _mm512_set1_epi32(127));
  const __m512i pair = _mm512_i32gather_epi32(i, (const void*)table, 2);
  const __m512i t0 = _mm512_srai_epi32(_mm512_slli_epi32(pair, 16), 16);
  const __m512i t1 = _mm512_srai_epi32(pair, 16);
  const __m512i d = _mm512_mullo_epi32(_mm512_sub_epi32(t1, t0), f);
  return _mm512_add_epi32(t0, _mm512_srai_epi32(_mm512_add_epi32(d, _mm512_set1_epi32(64)), 7));
}

static void interp_q15_array(const int16_t* table, const int16_t* in, int16_t* out, int32_t n,
                             int16_t (*scalar)(int16_t)) {
  int32_t i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m512i v = _mm512_cvtepi16_epi32(_mm256_loadu_si256((const __m256i*)(const void*)(in + i)));
    _mm256_storeu_si256((__m256i*)(void*)(out + i), _mm512_cvtepi32_epi16(interp_q15(table, v)));
  }
  for (; i < n; ++i) out[i] = scalar(in[i]);
}

static void sigmoid_q15_avx512(const int16_t* in, int16_t* out, int32_t n) {
  interp_q15_array(armloop_nn_sigmoid_table, in, out, n, armloop_nn_sigmoid_q15);
}

static void tanh_q15_avx512(const int16_t* in, int16_t* out, int32_t n) {
  interp_q15_array(armloop_nn_tanh_table, in, out, n, armloop_nn_tanh_q15);
}

/* ---- sat16(requantize(a) + requantize(b)), 16 lanes --------------------- */

/* rshift_round(acc * mult, 31 - shift) on the 8 even (odd = 0) or odd
 * (odd = 1) int32 lanes, as int64 lanes. */
AL_INLINE __m512i requant_half(__m512i acc, __m512i mult, __m512i shift, int odd) {
  const __m512i lo32 = _mm512_set1_epi64(0xffffffffll);
  __m512i r = _mm512_sub_epi32(_mm512_set1_epi32(31), shift);
  __m512i prod;
  if (odd) {
    acc = _mm512_srli_epi64(acc, 32);
    mult = _mm512_srli_epi64(mult, 32);
    r = _mm512_srli_epi64(r, 32);
  } else {
    r = _mm512_and_si512(r, lo32);
  }
  prod = _mm512_mul_epi32(acc, mult); /* signed low dwords -> int64 */
  prod = _mm512_add_epi64(prod, _mm512_sllv_epi64(_mm512_set1_epi64(1), _mm512_sub_epi64(r, _mm512_set1_epi64(1))));
  return _mm512_srav_epi64(prod, r);
}

static void requant2_sat16_avx512(const int32_t* a, const int32_t* am, const int32_t* as, const int32_t* b,
                                  const int32_t* bm, const int32_t* bs, int16_t* out, int32_t n) {
  const __m512i lo = _mm512_set1_epi64(-32768);
  const __m512i hi = _mm512_set1_epi64(32767);
  int32_t i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m512i va = _mm512_loadu_si512((const void*)(a + i));
    const __m512i vam = _mm512_loadu_si512((const void*)(am + i));
    const __m512i vas = _mm512_loadu_si512((const void*)(as + i));
    const __m512i vb = _mm512_loadu_si512((const void*)(b + i));
    const __m512i vbm = _mm512_loadu_si512((const void*)(bm + i));
    const __m512i vbs = _mm512_loadu_si512((const void*)(bs + i));
    __m512i e = _mm512_add_epi64(requant_half(va, vam, vas, 0), requant_half(vb, vbm, vbs, 0));
    __m512i o = _mm512_add_epi64(requant_half(va, vam, vas, 1), requant_half(vb, vbm, vbs, 1));
    e = _mm512_min_epi64(_mm512_max_epi64(e, lo), hi);
    o = _mm512_min_epi64(_mm512_max_epi64(o, lo), hi);
    _mm256_storeu_si256((__m256i*)(void*)(out + i),
                        _mm512_cvtepi32_epi16(_mm512_mask_blend_epi32((__mmask16)0xAAAA, e, _mm512_slli_epi64(o, 32))));
  }
  if (i < n) armloop_nn_requant2_sat16_portable(a + i, am + i, as + i, b + i, bm + i, bs + i, out + i, n - i);
}

static void gru_n_sat16_avx512(const int32_t* a, const int32_t* am, const int32_t* as, const int32_t* b,
                               const int32_t* bm, const int32_t* bs, const int16_t* r, int16_t* out, int32_t n) {
  const __m512i lo16 = _mm512_set1_epi64(-32768);
  const __m512i hi16 = _mm512_set1_epi64(32767);
  const __m512i half = _mm512_set1_epi64(1 << 14);
  int32_t i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m512i va = _mm512_loadu_si512((const void*)(a + i));
    const __m512i vam = _mm512_loadu_si512((const void*)(am + i));
    const __m512i vas = _mm512_loadu_si512((const void*)(as + i));
    const __m512i vb = _mm512_loadu_si512((const void*)(b + i));
    const __m512i vbm = _mm512_loadu_si512((const void*)(bm + i));
    const __m512i vbs = _mm512_loadu_si512((const void*)(bs + i));
    const __m512i vr = _mm512_cvtepi16_epi32(_mm256_loadu_si256((const __m256i*)(const void*)(r + i)));
    __m512i res[2];
    int odd;
    for (odd = 0; odd < 2; ++odd) {
      const __m512i gx = requant_half(va, vam, vas, odd);
      const __m512i gh = _mm512_min_epi64(_mm512_max_epi64(requant_half(vb, vbm, vbs, odd), lo16), hi16);
      const __m512i rr = odd ? _mm512_srli_epi64(vr, 32) : vr;
      /* r * gh: |.| < 2^30, the signed low dwords' product is exact */
      const __m512i t = _mm512_srai_epi64(_mm512_add_epi64(_mm512_mul_epi32(rr, gh), half), 15);
      res[odd] = _mm512_min_epi64(_mm512_max_epi64(_mm512_add_epi64(gx, t), lo16), hi16);
    }
    _mm256_storeu_si256((__m256i*)(void*)(out + i),
                        _mm512_cvtepi32_epi16(_mm512_mask_blend_epi32((__mmask16)0xAAAA, res[0],
                                                                      _mm512_slli_epi64(res[1], 32))));
  }
  if (i < n) armloop_nn_gru_n_sat16_portable(a + i, am + i, as + i, b + i, bm + i, bs + i, r + i, out + i, n - i);
}

const armloop_nn_kernels armloop_nn_kernels_avx512vnni = {
    "avx512vnni",       mv_f32_avx512,     mv_s8_avx512,          sigmoid_f32_avx512, tanh_f32_avx512,
    sigmoid_q15_avx512, tanh_q15_avx512, requant2_sat16_avx512, gru_n_sat16_avx512,
};

#else
/* Not targeted by this compiler: nothing here (ISO C wants a declaration). */
typedef int armloop_nn_avx512_not_built;
#endif
