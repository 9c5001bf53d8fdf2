#include "previo/vision/reference_tiles.h"

#include <cmath>

namespace previo {

void referenceTiles(const PyramidView& pyramid, const Eigen::Vector2d& px, float* out) {
  const double half = 0.5 * (kTile - 1);
  for (std::size_t l = 0; l < pyramid.size(); ++l) {
    const double s = std::exp2(-static_cast<double>(l));
    const double cx = (px.x() + 0.5) * s - 0.5, cy = (px.y() + 0.5) * s - 0.5;
    for (int i = 0; i < kTile; ++i)
      for (int j = 0; j < kTile; ++j)
        *out++ = static_cast<float>(sampleClamped(pyramid[l].data, pyramid[l].width, pyramid[l].height, cx + (j - half), cy + (i - half)));
  }
}

BorderedPatch borderedPatchAt(const GreyImageView& img, const Eigen::Vector2d& px) {
  const double half = 0.5 * (kBorderedPatch - 1);
  BorderedPatch P;
  for (int i = 0; i < kBorderedPatch; ++i)
    for (int j = 0; j < kBorderedPatch; ++j) P(i, j) = sampleClamped(img.data, img.width, img.height, px.x() + (j - half), px.y() + (i - half));
  return P;
}

}  // namespace previo
