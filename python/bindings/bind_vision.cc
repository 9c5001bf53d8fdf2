// The front-end's map search (docs/frontend.md, Re-observation): previo/vision/map_search.h and
// patch_alignment.h over numpy arrays. The Python front-end selects the candidates, projects them with its
// camera model and builds the pyramid (previo.frontend.reproject, patch_align).
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <string>

#include "bindings.h"
#include "previo/vision/map_search.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace previo::py {

namespace {
using ImageArray = nb::ndarray<const std::uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using IntArray = nb::ndarray<const int64_t, nb::c_contig, nb::device::cpu>;
using TileArray = nb::ndarray<const float, nb::ndim<4>, nb::c_contig, nb::device::cpu>;
using DoubleArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using FoundMask = Eigen::Matrix<bool, Eigen::Dynamic, 1>;
using Pixels = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

void require(bool ok, const std::string& what) {
  if (!ok) throw nb::value_error(("search_map_points: " + what).c_str());
}

PyramidAtlasView atlasView(const ImageArray& image, const IntArray& x0, const IntArray& shape) {
  const std::size_t n = x0.ndim() == 1 ? x0.shape(0) : 0;
  require(n > 0 && shape.ndim() == 2 && shape.shape(0) == n && shape.shape(1) == 2,
          "level_x0 must have shape (L,) and level_shape (L, 2) (height, width per level)");
  PyramidAtlasView a;
  a.image = {image.data(), static_cast<int>(image.shape(1)), static_cast<int>(image.shape(0))};
  for (std::size_t l = 0; l < n; ++l) {
    const int64_t c = x0.data()[l], h = shape.data()[2 * l], w = shape.data()[2 * l + 1];
    require(c >= 0 && h > kPatch && w > kPatch && c + w <= a.image.width && h <= a.image.height,
            "level " + std::to_string(l) + " does not fit in the atlas image (or is smaller than a patch)");
    a.x0.push_back(static_cast<int>(c));
    a.height.push_back(static_cast<int>(h));
    a.width.push_back(static_cast<int>(w));
  }
  return a;
}

nb::tuple searchMapPoints(const ImageArray& image, const IntArray& level_x0, const IntArray& level_shape,
                          const TileArray& tiles, const DoubleArray& neighbour_px, const DoubleArray& predicted_px,
                          std::tuple<int, int> image_size, int top_level, double warp_step_px, double min_texture,
                          double min_ncc, double max_shift_px) {
  const PyramidAtlasView atlas = atlasView(image, level_x0, level_shape);
  const std::size_t K = tiles.shape(0);
  require(tiles.shape(1) >= 1 && tiles.shape(2) == kTile && tiles.shape(3) == kTile,
          "tiles must have shape (K, levels, 32, 32)");
  require(neighbour_px.ndim() == 3 && neighbour_px.shape(0) == K && neighbour_px.shape(1) == 3 &&
              neighbour_px.shape(2) == 2,
          "neighbour_px must have shape (K, 3, 2) with K the tiles' count");
  require(predicted_px.ndim() == 2 && predicted_px.shape(0) == K && predicted_px.shape(1) == 2,
          "predicted_px must have shape (K, 2) with K the tiles' count");
  require(top_level >= 0 && static_cast<std::size_t>(top_level) < atlas.x0.size(),
          "top_level must be a level of the atlas");
  MapSearchSettings s;
  s.top_level = top_level;
  s.warp_step_px = warp_step_px;
  s.min_texture = min_texture;
  s.min_ncc = min_ncc;
  s.max_shift_px = max_shift_px;
  s.image_width = std::get<0>(image_size);
  s.image_height = std::get<1>(image_size);
  FoundMask found(K);
  Pixels px(K, 2);
  const int n_levels = static_cast<int>(tiles.shape(1));
  const double* nb_px = neighbour_px.data();
  const double* pred = predicted_px.data();
  for (std::size_t k = 0; k < K; ++k) {
    MapPointQuery q;
    q.tiles = tiles.data() + k * n_levels * kTile * kTile;
    q.n_levels = n_levels;
    q.neighbour_px = Eigen::Map<const Eigen::Matrix<double, 3, 2, Eigen::RowMajor>>(nb_px + 6 * k);
    q.predicted = Eigen::Vector2d(pred[2 * k], pred[2 * k + 1]);
    const MapPointFound f = searchMapPoint(atlas, q, s);
    found(k) = f.found;
    px.row(k) = f.px.transpose();
  }
  return nb::make_tuple(found, px);
}

Eigen::VectorXd patchTextures(const DoubleArray& patches) {
  if (patches.ndim() != 3 || patches.shape(1) != kBorderedPatch || patches.shape(2) != kBorderedPatch)
    throw nb::value_error("patch_texture: patches must have shape (K, 10, 10)");
  Eigen::VectorXd out(patches.shape(0));
  for (std::size_t k = 0; k < patches.shape(0); ++k)
    out(k) = patchTexture(Eigen::Map<const BorderedPatch>(patches.data() + k * kBorderedPatch * kBorderedPatch));
  return out;
}
}  // namespace

void bindVision(nb::module_& m) {
  m.attr("MAP_SEARCH_PATCH") = kPatch;  // side of the aligned patch [px at its level]
  m.attr("MAP_SEARCH_TILE") = kTile;    // side of a stored reference tile per level [px]
  m.def("search_map_points", &searchMapPoints, "atlas"_a, "level_x0"_a, "level_shape"_a, "tiles"_a,
        "neighbour_px"_a, "predicted_px"_a, "image_size"_a, "top_level"_a, "warp_step_px"_a, "min_texture"_a,
        "min_ncc"_a, "max_shift_px"_a,
        "Feature alignment of map points in a new image (previo/vision/map_search.h). atlas: uint8 pyramid "
        "levels side by side (level_x0 (L,), level_shape (L, 2) height, width); tiles (K, levels, 32, 32) "
        "float32 reference tiles; neighbour_px (K, 3, 2): projections of each reference pixel and its "
        "neighbours warp_step_px to the right and below on the point's fronto-parallel plane (NaN behind the "
        "camera); predicted_px (K, 2) the start; image_size (width, height). Returns (found (K,) bool, "
        "pixels (K, 2), level 0).");
  m.def("patch_texture", &patchTextures, "patches"_a,
        "RMS gradient [grey levels / px] along the weakest direction of each bordered 10 x 10 patch (K, 10, "
        "10) after gain and offset are taken out (previo/vision/patch_alignment.h).");
}

}  // namespace previo::py
