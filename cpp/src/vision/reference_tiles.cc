#include "previo/vision/reference_tiles.h"

#include <cmath>

namespace previo {

namespace {

double sampleClamped(const GreyImageView& img, double x, double y) {
  x = std::fmin(std::fmax(x, 0.0), img.width - 1.001);  // fmax maps NaN to 0
  y = std::fmin(std::fmax(y, 0.0), img.height - 1.001);
  const double x0 = std::floor(x), y0 = std::floor(y), fx = x - x0, fy = y - y0;
  const std::uint8_t* v = img.data + static_cast<std::ptrdiff_t>(y0) * img.width + static_cast<std::ptrdiff_t>(x0);
  return (v[0] * (1 - fx) + v[1] * fx) * (1 - fy) + (v[img.width] * (1 - fx) + v[img.width + 1] * fx) * fy;
}

}  // namespace

void referenceTiles(const PyramidView& pyramid, const Eigen::Vector2d& px, float* out) {
  const double half = 0.5 * (kTile - 1);
  for (std::size_t l = 0; l < pyramid.size(); ++l) {
    const double s = std::exp2(-static_cast<double>(l));
    const double cx = (px.x() + 0.5) * s - 0.5, cy = (px.y() + 0.5) * s - 0.5;
    for (int i = 0; i < kTile; ++i)
      for (int j = 0; j < kTile; ++j)
        *out++ = static_cast<float>(sampleClamped(pyramid[l], cx + (j - half), cy + (i - half)));
  }
}

BorderedPatch borderedPatchAt(const GreyImageView& img, const Eigen::Vector2d& px) {
  const double half = 0.5 * (kBorderedPatch - 1);
  BorderedPatch P;
  for (int i = 0; i < kBorderedPatch; ++i)
    for (int j = 0; j < kBorderedPatch; ++j) P(i, j) = sampleClamped(img, px.x() + (j - half), px.y() + (i - half));
  return P;
}

}  // namespace previo
