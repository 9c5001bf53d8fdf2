// The front-end's map search (docs/frontend.md, Re-observation): previo/vision/map_candidates.h,
// map_search.h and patch_alignment.h over numpy arrays. The Python front-end orders the steps, projects
// with its camera model and builds the pyramid (previo.frontend.reproject, patch_align).
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <string>

#include "bindings.h"
#include "previo/vision/map_candidates.h"
#include "previo/vision/map_search.h"
#include "previo/vision/reference_tiles.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace previo::py {

namespace {
using ImageArray = nb::ndarray<const std::uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using TileArray = nb::ndarray<const float, nb::ndim<4>, nb::c_contig, nb::device::cpu>;
using DoubleArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using BoolArray = nb::ndarray<const bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using FoundMask = Eigen::Matrix<bool, Eigen::Dynamic, 1>;
using Indices = Eigen::Matrix<std::int64_t, Eigen::Dynamic, 1>;
using Pixels = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

void require(bool ok, const std::string& what) {
  if (!ok) throw nb::value_error(("search_map_points: " + what).c_str());
}

PyramidView pyramidView(const std::vector<ImageArray>& levels) {
  require(!levels.empty(), "levels must hold at least the image");
  PyramidView p;
  for (std::size_t l = 0; l < levels.size(); ++l) {
    const int w = static_cast<int>(levels[l].shape(1)), h = static_cast<int>(levels[l].shape(0));
    require(w > kPatch && h > kPatch, "level " + std::to_string(l) + " is smaller than a patch");
    if (l > 0)
      require(w == (p[l - 1].width + 1) / 2 && h == (p[l - 1].height + 1) / 2,
              "level " + std::to_string(l) + " is not the previous level halved (cv2.pyrDown)");
    p.push_back({levels[l].data(), w, h});
  }
  return p;
}

nb::tuple searchMapPoints(const std::vector<ImageArray>& levels, const TileArray& tiles, const DoubleArray& neighbour_px, const DoubleArray& predicted_px,
                          std::tuple<int, int> image_size, int top_level, double warp_step_px, double min_texture,
                          double min_ncc, double max_shift_px) {
  const PyramidView pyramid = pyramidView(levels);
  const std::size_t K = tiles.shape(0);
  require(tiles.shape(1) >= 1 && tiles.shape(2) == kTile && tiles.shape(3) == kTile,
          "tiles must have shape (K, levels, 32, 32)");
  require(neighbour_px.ndim() == 3 && neighbour_px.shape(0) == K && neighbour_px.shape(1) == 3 &&
              neighbour_px.shape(2) == 2,
          "neighbour_px must have shape (K, 3, 2) with K the tiles' count");
  require(predicted_px.ndim() == 2 && predicted_px.shape(0) == K && predicted_px.shape(1) == 2,
          "predicted_px must have shape (K, 2) with K the tiles' count");
  require(top_level >= 0 && static_cast<std::size_t>(top_level) < pyramid.size(),
          "top_level must be a level of the pyramid");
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
    const MapPointFound f = searchMapPoint(pyramid, q, s);
    found(k) = f.found;
    px.row(k) = f.px.transpose();
  }
  return nb::make_tuple(found, px);
}

bool hasRows(const DoubleArray& a, std::size_t n, std::size_t cols) {
  return a.ndim() == 2 && a.shape(0) == n && a.shape(1) == cols;
}

nb::tuple mapPointsInView(const DoubleArray& X_W, const DoubleArray& ref_centre, const BoolArray& live,
                          const Eigen::Matrix3d& R_WC, const Eigen::Vector3d& p_WC, double cos_max) {
  const std::size_t N = live.shape(0);
  if (!hasRows(X_W, N, 3) || !hasRows(ref_centre, N, 3))
    throw nb::value_error("map_points_in_view: X_W and ref_centre must have shape (N, 3), live (N,)");
  const PointsInView v = pointsInView(X_W.data(), ref_centre.data(), live.data(), N, R_WC, p_WC, cos_max);
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> X_C(v.rows.size(), 3);
  for (std::size_t k = 0; k < v.rows.size(); ++k) X_C.row(k) = v.X_C[k].transpose();
  return nb::make_tuple(Indices(Eigen::Map<const Indices>(v.rows.data(), v.rows.size())), X_C,
                        Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(v.cos_view.data(), v.cos_view.size())));
}

Indices pickCells(const DoubleArray& uv, const DoubleArray& cos_view, const DoubleArray& live_px, double cell_px,
                  int grid_rows, int grid_cols, std::tuple<int, int> image_size, double margin, std::size_t n) {
  const std::size_t M = uv.ndim() == 2 ? uv.shape(0) : 0;
  if (!hasRows(uv, M, 2) || cos_view.ndim() != 1 || cos_view.shape(0) != M)
    throw nb::value_error("pick_one_per_cell: uv must have shape (M, 2) and cos_view (M,)");
  const std::size_t L = live_px.ndim() == 2 ? live_px.shape(0) : 0;
  if (!hasRows(live_px, L, 2)) throw nb::value_error("pick_one_per_cell: live_px must have shape (L, 2)");
  if (grid_rows < 1 || grid_cols < 1 || !(cell_px > 0))
    throw nb::value_error("pick_one_per_cell: the grid needs a positive cell size and at least one cell");
  const CellGrid grid{cell_px, grid_rows, grid_cols, std::get<0>(image_size), std::get<1>(image_size)};
  const std::vector<std::int64_t> pick = pickOnePerCell(uv.data(), cos_view.data(), M, live_px.data(), L, grid, margin, n);
  return Indices(Eigen::Map<const Indices>(pick.data(), pick.size()));
}

// (K, 3, 3): per point its reference pixel's and two neighbours' points in the current camera.
nb::ndarray<nb::numpy, double, nb::ndim<3>> patchPlanePointsBatch(const DoubleArray& X_W, const DoubleArray& R_ref,
                                                                  const DoubleArray& ref_centre, const DoubleArray& xn,
                                                                  const Eigen::Matrix3d& R_WC, const Eigen::Vector3d& p_WC) {
  const std::size_t K = X_W.ndim() == 2 ? X_W.shape(0) : 0;
  if (!hasRows(X_W, K, 3) || !hasRows(ref_centre, K, 3) || !hasRows(xn, 3 * K, 2) || R_ref.ndim() != 3 ||
      R_ref.shape(0) != K || R_ref.shape(1) != 3 || R_ref.shape(2) != 3)
    throw nb::value_error(
        "patch_plane_points: X_W and ref_centre must have shape (K, 3), R_ref (K, 3, 3) and xn (3 K, 2)");
  double* out = new double[9 * K];
  nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  for (std::size_t k = 0; k < K; ++k) {
    Eigen::Matrix<double, 3, 2> x;
    for (int i = 0; i < 3; ++i) x.row(i) << xn.data()[2 * (i * K + k)], xn.data()[2 * (i * K + k) + 1];
    const Eigen::Matrix3d P = patchPlanePoints(
        Eigen::Map<const Eigen::Vector3d>(X_W.data() + 3 * k),
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R_ref.data() + 9 * k),
        Eigen::Map<const Eigen::Vector3d>(ref_centre.data() + 3 * k), x, R_WC, p_WC);
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(out + 9 * k) = P;
  }
  return nb::ndarray<nb::numpy, double, nb::ndim<3>>(out, {K, 3, 3}, owner);
}

std::size_t pixelRows(const DoubleArray& px, const char* what) {
  if (px.ndim() != 2 || px.shape(1) != 2) throw nb::value_error((std::string(what) + ": px must have shape (K, 2)").c_str());
  return px.shape(0);
}

nb::ndarray<nb::numpy, float, nb::ndim<4>> referenceTilesBatch(const std::vector<ImageArray>& levels,
                                                               const DoubleArray& px) {
  const std::size_t K = pixelRows(px, "reference_tiles");
  PyramidView pyramid;
  for (const ImageArray& l : levels) {
    if (l.shape(0) < 2 || l.shape(1) < 2) throw nb::value_error("reference_tiles: every level needs 2 x 2 pixels");
    pyramid.push_back({l.data(), static_cast<int>(l.shape(1)), static_cast<int>(l.shape(0))});
  }
  const std::size_t per_point = pyramid.size() * kTile * kTile;
  float* out = new float[K * per_point];
  nb::capsule owner(out, [](void* p) noexcept { delete[] static_cast<float*>(p); });
  for (std::size_t k = 0; k < K; ++k)
    referenceTiles(pyramid, Eigen::Vector2d(px.data()[2 * k], px.data()[2 * k + 1]), out + k * per_point);
  return nb::ndarray<nb::numpy, float, nb::ndim<4>>(out, {K, pyramid.size(), std::size_t(kTile), std::size_t(kTile)},
                                                    owner);
}

Eigen::VectorXd patchTextures(const ImageArray& image, const DoubleArray& px) {
  const std::size_t K = pixelRows(px, "patch_texture");
  if (image.shape(0) < 2 || image.shape(1) < 2) throw nb::value_error("patch_texture: the image needs 2 x 2 pixels");
  const GreyImageView img{image.data(), static_cast<int>(image.shape(1)), static_cast<int>(image.shape(0))};
  Eigen::VectorXd out(K);
  for (std::size_t k = 0; k < K; ++k)
    out(k) = patchTexture(borderedPatchAt(img, Eigen::Vector2d(px.data()[2 * k], px.data()[2 * k + 1])));
  return out;
}
}  // namespace

void bindVision(nb::module_& m) {
  m.attr("MAP_SEARCH_PATCH") = kPatch;  // side of the aligned patch [px at its level]
  m.attr("MAP_SEARCH_TILE") = kTile;    // side of a stored reference tile per level [px]
  m.def("search_map_points", &searchMapPoints, "levels"_a, "tiles"_a,
        "neighbour_px"_a, "predicted_px"_a, "image_size"_a, "top_level"_a, "warp_step_px"_a, "min_texture"_a,
        "min_ncc"_a, "max_shift_px"_a,
        "Feature alignment of map points in a new image (previo/vision/map_search.h). levels: the uint8 "
        "pyramid (cv2.pyrDown); tiles (K, levels, 32, 32) "
        "float32 reference tiles; neighbour_px (K, 3, 2): projections of each reference pixel and its "
        "neighbours warp_step_px to the right and below on the point's fronto-parallel plane (NaN behind the "
        "camera); predicted_px (K, 2) the start; image_size (width, height). Returns (found (K,) bool, "
        "pixels (K, 2), level 0).");
  m.def("map_points_in_view", &mapPointsInView, "X_W"_a, "ref_centre"_a, "live"_a, "R_WC"_a, "p_WC"_a, "cos_max"_a,
        "The map rows (N,) that could be seen from the camera pose before projection "
        "(previo/vision/map_candidates.h): not live, finite, more than 0.1 m in front, within acos(cos_max) of "
        "the reference view, bearing within 4 (|x/z|, |y/z|). Returns (rows, X_C (M, 3), cos_view (M,)).");
  m.def("pick_one_per_cell", &pickCells, "uv"_a, "cos_view"_a, "live_px"_a, "cell_px"_a, "grid_rows"_a, "grid_cols"_a,
        "image_size"_a, "margin"_a, "n"_a,
        "Indices of at most n projected candidates uv (M, 2), at least margin px inside the image "
        "(width, height), one per grid cell free of live pixels (L, 2), the largest cos_view first.");
  m.def("patch_plane_points", &patchPlanePointsBatch, "X_W"_a, "R_ref"_a, "ref_centre"_a, "xn"_a, "R_WC"_a, "p_WC"_a,
        "(K, 3, 3): each point's reference pixel and its two neighbours (xn (3 K, 2): the K reference pixels' "
        "undistorted normalized coordinates, then the K right and the K lower neighbours') on the plane "
        "through X_W (K, 3) parallel to its reference image plane (R_ref (K, 3, 3), ref_centre (K, 3)), in "
        "the camera (R_WC, p_WC) (previo/vision/map_search.h).");
  m.def("reference_tiles", &referenceTilesBatch, "levels"_a, "px"_a,
        "(K, levels, 32, 32) float32: the tiles of each level-0 pixel px (K, 2) at every level of the uint8 "
        "pyramid (previo/vision/reference_tiles.h).");
  m.def("patch_texture", &patchTextures, "image"_a, "px"_a,
        "(K,): RMS gradient [grey levels / px] along the weakest direction, once gain and offset are taken "
        "out, of the bordered 10 x 10 patch of the uint8 image centred on each pixel px (K, 2) "
        "(previo/vision/reference_tiles.h, patch_alignment.h).");
}

}  // namespace previo::py
