// PNG's row filters reversed (PNG specification, section 9 "Filtering"): the decoded image from the
// inflated IDAT stream, whose rows each start with a filter-type byte. The PNG reader
// (previo.datasets.png, docs/datasets.md "Images") parses the chunks and inflates with zlib; this is the
// byte-serial part, which is most of a decode of EuRoC's barely compressed 8-bit images.
#pragma once
#include <cstddef>
#include <cstdint>

namespace previo {

// The filter types of section 9.2.
enum class PngFilter : std::uint8_t { kNone = 0, kSub = 1, kUp = 2, kAverage = 3, kPaeth = 4 };

// `rows` filtered rows of `1 + row_bytes` bytes each in `filtered` (the inflated stream of a
// non-interlaced image) into `out` (rows x row_bytes), with `bpp` bytes per complete pixel (1 for 8-bit
// gray, 2 for 16-bit gray, ...; at least 1). Returns -1, or the first row whose filter-type byte is not
// one of section 9.2's (out is then undefined from that row on).
int unfilterPngRows(const std::uint8_t* filtered, int rows, std::size_t row_bytes, int bpp, std::uint8_t* out);

}  // namespace previo
