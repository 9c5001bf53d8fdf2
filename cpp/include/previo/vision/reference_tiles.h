// The reference patches a map point keeps (docs/frontend.md, Re-observation, step 1): a kTile x kTile tile
// of the keyframe image around its pixel at every pyramid level (the map search warps its templates from
// them, map_search.h), and the bordered patch whose texture decides whether the point is kept. Samples are
// bilinear; beyond the image border the border repeats (coordinates clamped to [0, size - 1.001]).
#pragma once
#include "previo/vision/map_search.h"

namespace previo {

// Tile pixel (i, j) of level l at level coordinates to_level(px) + (j, i) - (kTile - 1) / 2; out holds
// pyramid.size() tiles, row-major.
void referenceTiles(const PyramidView& pyramid, const Eigen::Vector2d& px, float* out);

// The bordered patch of img centred on px: pixel (i, j) at px + (j, i) - (kBorderedPatch - 1) / 2.
BorderedPatch borderedPatchAt(const GreyImageView& img, const Eigen::Vector2d& px);

}  // namespace previo
