#include "previo/image/png_rows.h"

#include <cstdlib>
#include <cstring>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace previo {
namespace {

using Byte = std::uint8_t;

// The predictor of section 9.2 from a (left), b (up) and c (up-left); Paeth's ties go to a, then b.
template <PngFilter F>
inline int predict(int a, int b, int c) {
  if constexpr (F == PngFilter::kSub) return a;
  if constexpr (F == PngFilter::kUp) return b;
  if constexpr (F == PngFilter::kAverage) return (a + b) >> 1;
  if constexpr (F == PngFilter::kPaeth) {
    const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
    const int ab = pb < pa ? b : a, pab = pb < pa ? pb : pa;  // branch-free: the choice is data, not a jump
    return pc < pab ? c : ab;
  }
  return 0;
}

// Columns [from, n) of one row; from is 0 but with one byte per pixel (the wavefront's heads and tails).
// With one or two bytes per pixel (8- and 16-bit gray) the left bytes stay in registers: reading them
// back from `out` would put a store-to-load round trip in the serial chains.
template <PngFilter F>
void rowFrom(const Byte* x, const Byte* up, Byte* out, std::size_t n, std::size_t bpp, std::size_t from) {
  std::size_t i = from;
  for (; i < n && i < bpp; ++i) out[i] = static_cast<Byte>(x[i] + predict<F>(0, up[i], 0));
  if (i >= n) return;
  if (bpp == 1) {
    Byte a = out[i - 1];
    for (; i < n; ++i) {
      a = static_cast<Byte>(x[i] + predict<F>(a, up[i], up[i - 1]));
      out[i] = a;
    }
    return;
  }
  if (bpp == 2) {  // two chains, the pixel's high and low bytes, interleaved
    Byte a0 = out[0], a1 = out[1];  // i == 2
    for (; i + 1 < n; i += 2) {
      a0 = static_cast<Byte>(x[i] + predict<F>(a0, up[i], up[i - 2]));
      a1 = static_cast<Byte>(x[i + 1] + predict<F>(a1, up[i + 1], up[i - 1]));
      out[i] = a0;
      out[i + 1] = a1;
    }
    if (i < n) out[i] = static_cast<Byte>(x[i] + predict<F>(a0, up[i], up[i - 2]));
    return;
  }
  for (; i < n; ++i) out[i] = static_cast<Byte>(x[i] + predict<F>(out[i - bpp], up[i], up[i - bpp]));
}

// The row's filter byte checked; false for an undefined type.
bool unfilterRow(Byte filter, const Byte* x, const Byte* up, Byte* out, std::size_t n, std::size_t bpp,
                 std::size_t from) {
  switch (static_cast<PngFilter>(filter)) {
    case PngFilter::kNone: std::memcpy(out + from, x + from, n - from); return true;
    case PngFilter::kSub: rowFrom<PngFilter::kSub>(x, up, out, n, bpp, from); return true;
    case PngFilter::kUp: rowFrom<PngFilter::kUp>(x, up, out, n, bpp, from); return true;
    case PngFilter::kAverage: rowFrom<PngFilter::kAverage>(x, up, out, n, bpp, from); return true;
    case PngFilter::kPaeth: rowFrom<PngFilter::kPaeth>(x, up, out, n, bpp, from); return true;
  }
  return false;
}

#if defined(__SSE2__)
constexpr int kLanes = 8;   // rows of a block, one per 16-bit lane
constexpr int kChunk = 16;  // wavefront steps per load: 16 bytes of each row

// Eight 1-byte-per-pixel rows at once, as a wavefront: at step t, lane k (row y + k) reverses column
// t - k, whose left (a) is its own result of step t - 1, whose up (b) is lane k - 1's result of step t - 1,
// and whose up-left (c) is lane k - 1's of step t - 2, i.e. the step before's b. So every lane's chain
// advances by one byte per step, and each lane takes its row's predictor by a mask. The rows are read and
// written 16 bytes at a time at offsets skewed by the lane, and transposed to and from steps in registers.
// Columns that the wavefront does not reach (the first 16 - k and the last of each row) are done by
// rowFrom. Needs n >= 2 * kChunk; returns false (nothing written) on an undefined filter type.
bool wavefrontBlock(const Byte* filtered, const Byte* up, Byte* out, std::size_t n) {
  const Byte* x[kLanes];
  Byte* o[kLanes];
  alignas(16) std::int16_t sub[kLanes], upm[kLanes], avg[kLanes], paeth[kLanes];
  for (int k = 0; k < kLanes; ++k) {
    const Byte f = filtered[k * (n + 1)];
    if (f > static_cast<Byte>(PngFilter::kPaeth)) return false;
    x[k] = filtered + k * (n + 1) + 1;
    o[k] = out + k * n;
    const PngFilter type = static_cast<PngFilter>(f);  // the lane's predictor: all ones in its mask
    sub[k] = type == PngFilter::kSub ? -1 : 0;
    upm[k] = type == PngFilter::kUp ? -1 : 0;
    avg[k] = type == PngFilter::kAverage ? -1 : 0;
    paeth[k] = type == PngFilter::kPaeth ? -1 : 0;
  }
  // The head: row k up to column kChunk - k, so that step kChunk finds every lane's inputs.
  for (int k = 0; k < kLanes; ++k) unfilterRow(filtered[k * (n + 1)], x[k], k ? o[k - 1] : up, o[k], kChunk - k, 1, 0);
  const __m128i m_sub = _mm_load_si128(reinterpret_cast<const __m128i*>(sub));
  const __m128i m_up = _mm_load_si128(reinterpret_cast<const __m128i*>(upm));
  const __m128i m_avg = _mm_load_si128(reinterpret_cast<const __m128i*>(avg));
  const __m128i m_paeth = _mm_load_si128(reinterpret_cast<const __m128i*>(paeth));
  const __m128i zero = _mm_setzero_si128(), low_byte = _mm_set1_epi16(0xff);
  // State at step t = kChunk: A lane k = row k, column t - k - 1; B = row k - 1, column t - k (lane 0:
  // the row above); C = row k - 1, column t - k - 1.
  alignas(16) std::int16_t a0[kLanes], b0[kLanes], c0[kLanes];
  for (int k = 0; k < kLanes; ++k) {
    a0[k] = o[k][kChunk - k - 1];
    b0[k] = k ? o[k - 1][kChunk - k] : up[kChunk];
    c0[k] = k ? o[k - 1][kChunk - k - 1] : up[kChunk - 1];
  }
  __m128i A = _mm_load_si128(reinterpret_cast<const __m128i*>(a0));
  __m128i B = _mm_load_si128(reinterpret_cast<const __m128i*>(b0));
  __m128i C = _mm_load_si128(reinterpret_cast<const __m128i*>(c0));
  auto abs16 = [&](__m128i v) { return _mm_max_epi16(v, _mm_sub_epi16(zero, v)); };
  std::size_t base = kChunk;
  for (; base + kChunk <= n; base += kChunk) {
    // In: row k's bytes of columns base - k ... base - k + 15, transposed to one vector per step.
    __m128i r[kLanes];
    for (int k = 0; k < kLanes; ++k) r[k] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(x[k] + base - k));
    __m128i s8[8], s16[8], s32[8];
    for (int p = 0; p < 4; ++p) {
      s8[2 * p] = _mm_unpacklo_epi8(r[2 * p], r[2 * p + 1]);      // steps 0-7, rows 2p, 2p + 1
      s8[2 * p + 1] = _mm_unpackhi_epi8(r[2 * p], r[2 * p + 1]);  // steps 8-15
    }
    for (int h = 0; h < 2; ++h)
      for (int q = 0; q < 2; ++q) {  // rows 4q .. 4q + 3, steps 8h + 0-3 (lo) and 8h + 4-7 (hi)
        s16[4 * h + 2 * q] = _mm_unpacklo_epi16(s8[4 * q + h], s8[4 * q + 2 + h]);
        s16[4 * h + 2 * q + 1] = _mm_unpackhi_epi16(s8[4 * q + h], s8[4 * q + 2 + h]);
      }
    for (int g = 0; g < 4; ++g) {  // steps 4g .. 4g + 3, all 8 rows: two steps per vector
      s32[2 * g] = _mm_unpacklo_epi32(s16[(g / 2) * 4 + (g % 2)], s16[(g / 2) * 4 + 2 + (g % 2)]);
      s32[2 * g + 1] = _mm_unpackhi_epi32(s16[(g / 2) * 4 + (g % 2)], s16[(g / 2) * 4 + 2 + (g % 2)]);
    }
    __m128i res[kChunk / 2];
    for (int j = 0; j < kChunk; ++j) {
      const __m128i X = (j & 1) ? _mm_unpackhi_epi8(s32[j / 2], zero) : _mm_unpacklo_epi8(s32[j / 2], zero);
      const __m128i bc = _mm_sub_epi16(B, C), ac = _mm_sub_epi16(A, C);
      const __m128i pa = abs16(bc), pb = abs16(ac), pc = abs16(_mm_add_epi16(bc, ac));
      const __m128i not_a = _mm_or_si128(_mm_cmpgt_epi16(pa, pb), _mm_cmpgt_epi16(pa, pc));
      const __m128i to_c = _mm_cmpgt_epi16(pb, pc);
      const __m128i bc_pick = _mm_or_si128(_mm_and_si128(to_c, C), _mm_andnot_si128(to_c, B));
      const __m128i pth = _mm_or_si128(_mm_and_si128(not_a, bc_pick), _mm_andnot_si128(not_a, A));
      __m128i pred = _mm_and_si128(m_paeth, pth);
      pred = _mm_or_si128(pred, _mm_and_si128(m_sub, A));
      pred = _mm_or_si128(pred, _mm_and_si128(m_up, B));
      pred = _mm_or_si128(pred, _mm_and_si128(m_avg, _mm_srli_epi16(_mm_add_epi16(A, B), 1)));
      const __m128i O = _mm_and_si128(_mm_add_epi16(X, pred), low_byte);
      C = B;
      B = _mm_insert_epi16(_mm_slli_si128(O, 2), up[base + j + 1 < n ? base + j + 1 : n - 1], 0);
      A = O;
      if (j & 1)
        res[j / 2] = _mm_packus_epi16(res[j / 2], O);  // steps j - 1 and j, all rows
      else
        res[j / 2] = O;
    }
    // Out: back from steps to rows (row k's 16 bytes go to columns base - k ...).
    __m128i w[8], g16[8], g32[8];
    for (int m = 0; m < 8; ++m) w[m] = _mm_unpacklo_epi8(res[m], _mm_srli_si128(res[m], 8));  // row-major pairs
    for (int m = 0; m < 4; ++m) {
      g16[2 * m] = _mm_unpacklo_epi16(w[2 * m], w[2 * m + 1]);      // rows 0-3, steps 4m .. 4m + 3
      g16[2 * m + 1] = _mm_unpackhi_epi16(w[2 * m], w[2 * m + 1]);  // rows 4-7
    }
    for (int q = 0; q < 2; ++q)
      for (int h = 0; h < 2; ++h) {  // rows 4q + (0, 1) lo / (2, 3) hi, steps 8h .. 8h + 7
        g32[4 * q + 2 * h] = _mm_unpacklo_epi32(g16[4 * h + q], g16[4 * h + 2 + q]);
        g32[4 * q + 2 * h + 1] = _mm_unpackhi_epi32(g16[4 * h + q], g16[4 * h + 2 + q]);
      }
    for (int q = 0; q < 2; ++q)
      for (int pr = 0; pr < 2; ++pr) {  // rows 4q + 2pr and 4q + 2pr + 1
        const __m128i lo = g32[4 * q + pr], hi = g32[4 * q + 2 + pr];
        const int k = 4 * q + 2 * pr;
        _mm_storeu_si128(reinterpret_cast<__m128i*>(o[k] + base - k), _mm_unpacklo_epi64(lo, hi));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(o[k + 1] + base - k - 1), _mm_unpackhi_epi64(lo, hi));
      }
  }
  // The tails: row k from column base - k on, in row order (each row's tail needs the row above's).
  for (int k = 0; k < kLanes; ++k)
    unfilterRow(filtered[k * (n + 1)], x[k], k ? o[k - 1] : up, o[k], n, 1, base - k);
  return true;
}
#endif

// Whether any of the rows [y0, y1) uses Average or Paeth: rows of None, Sub and Up alone are cheap
// enough one at a time (Sub is one add per byte), and the wavefront's transposes would cost more.
bool needsWavefront(const Byte* filtered, std::size_t stride, int y0, int y1) {
  for (int y = y0; y < y1; ++y)
    if (filtered[static_cast<std::size_t>(y) * stride] >= static_cast<Byte>(PngFilter::kAverage)) return true;
  return false;
}

}  // namespace

int unfilterPngRows(const Byte* filtered, int rows, std::size_t row_bytes, int bpp, Byte* out) {
  const std::size_t stride = row_bytes + 1;
#if defined(__SSE2__)
  // With several bytes per pixel, byte j of every pixel is a chain of its own (its left, up and up-left
  // are byte j of the neighbouring pixels), so the image is bpp images of one byte per pixel, each with
  // the rows' filter types: split, reversed by the wavefront, and interleaved back (16-bit gray).
  const std::size_t width = row_bytes / static_cast<std::size_t>(bpp);
  if (bpp > 1 && row_bytes % static_cast<std::size_t>(bpp) == 0 && width >= 2 * kChunk &&
      needsWavefront(filtered, stride, 0, rows)) {
    std::vector<Byte> plane(static_cast<std::size_t>(rows) * (width + 1));
    std::vector<Byte> plane_out(static_cast<std::size_t>(rows) * width);
    for (int j = 0; j < bpp; ++j) {
      for (int y = 0; y < rows; ++y) {
        const Byte* row = filtered + static_cast<std::size_t>(y) * stride;
        Byte* p = plane.data() + static_cast<std::size_t>(y) * (width + 1);
        p[0] = row[0];
        for (std::size_t i = 0; i < width; ++i) p[1 + i] = row[1 + i * bpp + j];
      }
      const int bad = unfilterPngRows(plane.data(), rows, width, 1, plane_out.data());
      if (bad >= 0) return bad;
      for (int y = 0; y < rows; ++y) {
        const Byte* p = plane_out.data() + static_cast<std::size_t>(y) * width;
        Byte* o = out + static_cast<std::size_t>(y) * row_bytes;
        for (std::size_t i = 0; i < width; ++i) o[i * bpp + j] = p[i];
      }
    }
    return -1;
  }
#endif
  const std::vector<Byte> zero_row(row_bytes, 0);  // the row above the first (section 9.2)
  const Byte* up = zero_row.data();
  int y = 0;
#if defined(__SSE2__)
  if (bpp == 1 && row_bytes >= 2 * kChunk)
    for (; y + kLanes <= rows; y += kLanes) {
      Byte* o = out + static_cast<std::size_t>(y) * row_bytes;
      if (!needsWavefront(filtered, stride, y, y + kLanes)) {
        for (int k = 0; k < kLanes; ++k) {
          const Byte* row = filtered + static_cast<std::size_t>(y + k) * stride;
          if (!unfilterRow(row[0], row + 1, up, o + k * row_bytes, row_bytes, 1, 0)) return y + k;
          up = o + k * row_bytes;
        }
        continue;
      }
      if (!wavefrontBlock(filtered + y * stride, up, o, row_bytes)) break;  // the rows below name the bad one
      up = o + (kLanes - 1) * row_bytes;
    }
#endif
  for (; y < rows; ++y) {
    const Byte* row = filtered + static_cast<std::size_t>(y) * stride;
    Byte* o = out + static_cast<std::size_t>(y) * row_bytes;
    if (!unfilterRow(row[0], row + 1, up, o, row_bytes, static_cast<std::size_t>(bpp), 0)) return y;
    up = o;
  }
  return -1;
}

}  // namespace previo
