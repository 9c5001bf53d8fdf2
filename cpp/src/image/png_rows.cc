#include "previo/image/png_rows.h"

#include <cstdlib>
#include <cstring>
#include <vector>

namespace previo {
namespace {

using Byte = std::uint8_t;

// The predictor of section 9.2 from a (left), b (up) and c (up-left); Paeth's ties go to a, then b.
template <PngFilter F>
inline int predict(int a, int b, int c) {
  if constexpr (F == PngFilter::kSub) return a;
  if constexpr (F == PngFilter::kAverage) return (a + b) >> 1;
  if constexpr (F == PngFilter::kPaeth) {
    const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
    const int ab = pb < pa ? b : a, pab = pb < pa ? pb : pa;  // branch-free: the choice is data, not a jump
    return pc < pab ? c : ab;
  }
  return 0;
}

// One row whose predictor uses the left neighbour. With one byte per pixel the left byte stays in a
// register: reading it back from `out` would put a store-to-load round trip in the serial chain.
template <PngFilter F>
void leftRow(const Byte* x, const Byte* up, Byte* out, std::size_t n, int bpp) {
  const int nb = static_cast<int>(n < static_cast<std::size_t>(bpp) ? n : bpp);
  for (int i = 0; i < nb; ++i) out[i] = static_cast<Byte>(x[i] + predict<F>(0, up[i], 0));
  if (bpp == 1) {
    Byte a = out[0];
    for (std::size_t i = 1; i < n; ++i) {
      a = static_cast<Byte>(x[i] + predict<F>(a, up[i], up[i - 1]));
      out[i] = a;
    }
    return;
  }
  for (std::size_t i = bpp; i < n; ++i) out[i] = static_cast<Byte>(x[i] + predict<F>(out[i - bpp], up[i], up[i - bpp]));
}

}  // namespace

int unfilterPngRows(const Byte* filtered, int rows, std::size_t row_bytes, int bpp, Byte* out) {
  const std::vector<Byte> zero_row(row_bytes, 0);  // the row above the first (section 9.2)
  const Byte* u = zero_row.data();
  for (int y = 0; y < rows; ++y) {
    const Byte* row = filtered + static_cast<std::size_t>(y) * (row_bytes + 1);
    const Byte* x = row + 1;
    Byte* o = out + static_cast<std::size_t>(y) * row_bytes;
    switch (static_cast<PngFilter>(row[0])) {
      case PngFilter::kNone:
        std::memcpy(o, x, row_bytes);
        break;
      case PngFilter::kSub:
        leftRow<PngFilter::kSub>(x, u, o, row_bytes, bpp);
        break;
      case PngFilter::kUp:
        for (std::size_t i = 0; i < row_bytes; ++i) o[i] = static_cast<Byte>(x[i] + u[i]);
        break;
      case PngFilter::kAverage:
        leftRow<PngFilter::kAverage>(x, u, o, row_bytes, bpp);
        break;
      case PngFilter::kPaeth:
        leftRow<PngFilter::kPaeth>(x, u, o, row_bytes, bpp);
        break;
      default:
        return y;
    }
    u = o;
  }
  return -1;
}

}  // namespace previo
