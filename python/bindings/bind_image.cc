// Image decoding helpers (previo/image/png_rows.h) for the PNG reader previo.datasets.png.
#include <nanobind/ndarray.h>

#include <cstring>
#include <string>

#include "bindings.h"
#include "previo/image/png_rows.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace previo::py {

namespace {
using Rows = nb::ndarray<nb::numpy, std::uint8_t, nb::ndim<2>>;

Rows unfilterPng(const nb::bytes& filtered, int rows, std::size_t row_bytes, int bpp) {
  if (rows < 1 || row_bytes < 1 || bpp < 1 || bpp > 8)
    throw nb::value_error(("png_unfilter: rows " + std::to_string(rows) + ", row_bytes " + std::to_string(row_bytes) +
                           ", bpp " + std::to_string(bpp) + " (need rows, row_bytes >= 1 and 1 <= bpp <= 8)")
                              .c_str());
  const std::size_t expected = static_cast<std::size_t>(rows) * (row_bytes + 1);
  if (filtered.size() != expected)
    throw nb::value_error(("png_unfilter: the image data holds " + std::to_string(filtered.size()) +
                           " bytes, its header asks for " + std::to_string(expected))
                              .c_str());
  auto* out = new std::uint8_t[static_cast<std::size_t>(rows) * row_bytes];
  nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<std::uint8_t*>(p); });
  int bad;
  {
    nb::gil_scoped_release release;  // a decode in a prefetch thread runs beside the front-end
    bad = unfilterPngRows(reinterpret_cast<const std::uint8_t*>(filtered.c_str()), rows, row_bytes, bpp, out);
  }
  if (bad >= 0) {
    const int type = static_cast<unsigned char>(filtered.c_str()[static_cast<std::size_t>(bad) * (row_bytes + 1)]);
    throw nb::value_error(("png_unfilter: row " + std::to_string(bad) + " has filter type " + std::to_string(type) +
                           " (0-4 are defined)")
                              .c_str());
  }
  return Rows(out, {static_cast<std::size_t>(rows), row_bytes}, owner);
}
}  // namespace

void bindImage(nb::module_& m) {
  m.def("png_unfilter", &unfilterPng, "filtered"_a, "rows"_a, "row_bytes"_a, "bpp"_a,
        "PNG's row filters reversed (previo/image/png_rows.h): filtered, the inflated data of a "
        "non-interlaced image, rows x (1 + row_bytes) bytes; bpp bytes per pixel. Returns (rows, row_bytes) "
        "uint8. Raises ValueError on a size that does not match or an undefined filter type.");
}

}  // namespace previo::py
