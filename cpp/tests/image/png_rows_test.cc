// The fast reversal of PNG's row filters against the specification's own formulas (PNG section 9.2,
// written out literally below), on random rows of every filter type, pixel size and odd widths.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include "previo/image/png_rows.h"

namespace previo {
namespace {

using Bytes = std::vector<std::uint8_t>;

int paethSpec(int a, int b, int c) {  // section 9.4, as written there
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  if (pb <= pc) return b;
  return c;
}

Bytes unfilterSpec(const Bytes& in, int rows, int n, int bpp) {
  Bytes out(static_cast<std::size_t>(rows) * n);
  for (int y = 0; y < rows; ++y)
    for (int i = 0; i < n; ++i) {
      const int x = in[static_cast<std::size_t>(y) * (n + 1) + 1 + i];
      auto at = [&](int yy, int ii) { return yy < 0 || ii < 0 ? 0 : int(out[static_cast<std::size_t>(yy) * n + ii]); };
      const int a = at(y, i - bpp), b = at(y - 1, i), c = at(y - 1, i - bpp);
      int pred = 0;
      switch (in[static_cast<std::size_t>(y) * (n + 1)]) {
        case 1: pred = a; break;
        case 2: pred = b; break;
        case 3: pred = (a + b) / 2; break;
        case 4: pred = paethSpec(a, b, c); break;
        default: break;
      }
      out[static_cast<std::size_t>(y) * n + i] = static_cast<std::uint8_t>((x + pred) & 0xff);
    }
  return out;
}

TEST(PngRows, EveryFilterMatchesTheSpecification) {
  std::mt19937 rng(7);
  for (int bpp : {1, 2, 3, 4, 6, 8})
    for (int pixels : {1, 2, 5, 31, 32, 33, 64, 100, 753}) {
      const int n = pixels * bpp, rows = 41;  // five blocks of eight rows and one more
      Bytes in(static_cast<std::size_t>(rows) * (n + 1));
      for (int y = 0; y < rows; ++y) {
        // Blocks of eight rows: all Paeth, every type, only None / Sub / Up (no wavefront), random.
        const int type = y < 8 ? 4 : y < 16 ? y % 5 : y < 24 ? y % 3 : static_cast<int>(rng() % 5);
        in[static_cast<std::size_t>(y) * (n + 1)] = static_cast<std::uint8_t>(type);
        // Small filtered values (real images' residuals) and full-range ones (Paeth's ties and wraps).
        for (int i = 0; i < n; ++i)
          in[static_cast<std::size_t>(y) * (n + 1) + 1 + i] = static_cast<std::uint8_t>(y % 2 ? rng() : rng() % 5);
      }
      Bytes out(static_cast<std::size_t>(rows) * n, 0xAB);
      ASSERT_EQ(unfilterPngRows(in.data(), rows, n, bpp, out.data()), -1);
      EXPECT_EQ(out, unfilterSpec(in, rows, n, bpp)) << "bpp " << bpp << ", " << pixels << " pixels per row";
    }
}

TEST(PngRows, PaethTiesGoToLeftThenUp) {
  // Every (a, b, c) in 0..255 with steps that hit the ties: one 1-pixel row below a 1-pixel row with
  // the left neighbour a, so the predictor is read off the second row's second byte.
  for (int a = 0; a < 256; a += 15)
    for (int b = 0; b < 256; b += 17)
      for (int c = 0; c < 256; c += 5) {
        // Row 0 (None): c, b; row 1 (Paeth): first byte gives a (its up is c, Paeth of (0, c, 0) is c).
        const Bytes in = {0, std::uint8_t(c), std::uint8_t(b), 4, std::uint8_t(a - c), 0};
        Bytes out(4);
        ASSERT_EQ(unfilterPngRows(in.data(), 2, 2, 1, out.data()), -1);
        ASSERT_EQ(out[2], a);
        EXPECT_EQ(out[3], paethSpec(a, b, c)) << a << " " << b << " " << c;
      }
}

TEST(PngRows, UndefinedFilterTypeNamesItsRow) {
  const Bytes in = {0, 1, 2, 1, 3, 4, 5, 7, 8};  // rows 0 and 1 valid, row 2 has filter type 5
  Bytes out(6);
  EXPECT_EQ(unfilterPngRows(in.data(), 3, 2, 1, out.data()), 2);
}

}  // namespace
}  // namespace previo
