// The search for a map point (previo/vision/map_search.h): the patch's plane points, the affine warp and
// search level, the template warped from the reference tiles, a point found at its pixel (also through the
// pass one level up), and the points that must not be found: a warp that cannot be computed, a
// textureless reference patch, a patch on the image border, a result too far from the prediction.
#include <gtest/gtest.h>

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <vector>

#include "previo/vision/map_search.h"
#include "previo/vision/reference_tiles.h"

namespace previo {
namespace {

double waves(double x, double y) {
  return 128.0 + 45.0 * std::sin(0.41 * x + 0.13 * y) + 35.0 * std::cos(0.37 * y - 0.21 * x + 0.5) +
         20.0 * std::sin(0.23 * x + 0.29 * y + 1.0);
}

// Fine and coarse structure: the fine waves (period ~7 px) limit the basin of a level-0 alignment, the
// coarse ones (~25 px) remain at level 1.
double texture(double x, double y) { return 0.5 * waves(2.2 * x, 2.2 * y) + 0.5 * waves(0.6 * x, 0.6 * y); }

// A 160 x 120 image of texture() and its 2 x 2 mean (level 1), with the reference tiles of
// a pixel at both levels sampled from them.
struct Scene {
  static constexpr int kW = 160, kH = 120;
  std::vector<std::uint8_t> pixels[2];
  PyramidView pyramid;
  std::vector<float> level[2];

  Scene() {
    level[0].resize(kW * kH);
    level[1].resize(kW * kH / 4);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) level[0][y * kW + x] = float(std::lround(texture(x, y)));
    for (int y = 0; y < kH / 2; ++y)
      for (int x = 0; x < kW / 2; ++x) {
        const float* a = &level[0][2 * y * kW + 2 * x];
        level[1][y * kW / 2 + x] = std::round(0.25f * (a[0] + a[1] + a[kW] + a[kW + 1]));
      }
    for (int l = 0; l < 2; ++l) {
      pixels[l].assign(level[l].begin(), level[l].end());
      pyramid.push_back({pixels[l].data(), kW >> l, kH >> l});
    }
  }

  // Tiles (2, kTile, kTile) of level-0 pixel px: bilinear, beyond the border the border repeats.
  std::vector<float> tiles(const Eigen::Vector2d& px) const {
    std::vector<float> out(2 * kTile * kTile);
    for (int l = 0; l < 2; ++l) {
      const int w = kW >> l, h = kH >> l;
      const double s = std::exp2(-l), cx = (px.x() + 0.5) * s - 0.5, cy = (px.y() + 0.5) * s - 0.5;
      for (int i = 0; i < kTile; ++i)
        for (int j = 0; j < kTile; ++j) {
          const double x = std::clamp(cx + j - 15.5, 0.0, w - 1.001), y = std::clamp(cy + i - 15.5, 0.0, h - 1.001);
          const int x0 = int(x), y0 = int(y);
          const double fx = x - x0, fy = y - y0;
          const float* v = &level[l][y0 * w + x0];
          out[(l * kTile + i) * kTile + j] =
              float((v[0] * (1 - fx) + v[1] * fx) * (1 - fy) + (v[w] * (1 - fx) + v[w + 1] * fx) * fy);
        }
    }
    return out;
  }
};

MapSearchSettings settings(int top_level) {
  MapSearchSettings s;
  s.top_level = top_level;
  s.image_width = Scene::kW;
  s.image_height = Scene::kH;
  return s;
}

// The query of a point seen without motion (A = I) from its reference pixel, predicted at `predicted`.
MapPointQuery query(const std::vector<float>& tiles, const Eigen::Vector2d& px, const Eigen::Vector2d& predicted) {
  MapPointQuery q;
  q.tiles = tiles.data();
  q.n_levels = 2;
  q.neighbour_px << px.x(), px.y(), px.x() + 4.0, px.y(), px.x(), px.y() + 4.0;
  q.predicted = predicted;
  return q;
}

TEST(MapSearch, AffineWarpAndSearchLevel) {
  Eigen::Matrix2d A0;
  A0 << 1.6, 0.3, -0.2, 1.4;
  Eigen::Matrix<double, 3, 2> nb;
  const Eigen::Vector2d c(100.0, 50.0);
  nb.row(0) = c.transpose();
  nb.row(1) = (c + A0 * Eigen::Vector2d(4.0, 0.0)).transpose();
  nb.row(2) = (c + A0 * Eigen::Vector2d(0.0, 4.0)).transpose();
  Eigen::Matrix2d A;
  ASSERT_TRUE(affineWarp(nb, 4.0, &A));
  EXPECT_LT((A - A0).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::Matrix<double, 3, 2> behind = nb;
  behind(2, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(affineWarp(behind, 4.0, &A));
  Eigen::Matrix<double, 3, 2> flat = nb;
  flat.row(2) = flat.row(0);  // the patch collapses to a line
  EXPECT_FALSE(affineWarp(flat, 4.0, &A));
  EXPECT_EQ(searchLevel(1.6 * Eigen::Matrix2d::Identity(), 2), 0);  // det 2.56
  EXPECT_EQ(searchLevel(2.5 * Eigen::Matrix2d::Identity(), 2), 1);  // det 6.25, / 4 at level 1
  EXPECT_EQ(searchLevel(5.0 * Eigen::Matrix2d::Identity(), 2), 2);
  EXPECT_EQ(searchLevel(5.0 * Eigen::Matrix2d::Identity(), 1), 1);
}

TEST(MapSearch, PatchPlanePointsLieOnTheFrontoParallelPlane) {
  const Eigen::Matrix3d R_ref = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1.0, -0.5, 0.3).normalized()).toRotationMatrix();
  const Eigen::Matrix3d R_cur = Eigen::AngleAxisd(-0.2, Eigen::Vector3d(0.1, 1.0, 0.2).normalized()).toRotationMatrix();
  const Eigen::Vector3d c_ref(0.3, -0.1, 0.2), p_cur(-0.2, 0.1, 0.5), X_ref(0.4, -0.3, 2.5);  // X in the reference camera
  const Eigen::Vector3d X_W = R_ref * X_ref + c_ref;
  Eigen::Matrix<double, 3, 2> xn;
  xn << X_ref.x() / X_ref.z(), X_ref.y() / X_ref.z(), 0.3, -0.1, 0.15, 0.05;
  const Eigen::Matrix3d P = patchPlanePoints(X_W, R_ref, c_ref, xn, R_cur, p_cur);
  EXPECT_LT((P.row(0).transpose() - R_cur.transpose() * (X_W - p_cur)).norm(), 1e-14);  // the point itself
  for (int k = 1; k < 3; ++k) {  // the neighbours: at the point's reference depth, on their rays
    const Eigen::Vector3d Q = R_ref.transpose() * (R_cur * P.row(k).transpose() + p_cur - c_ref);
    EXPECT_NEAR(Q.z(), X_ref.z(), 1e-14);
    EXPECT_NEAR(Q.x() / Q.z(), xn(k, 0), 1e-14);
    EXPECT_NEAR(Q.y() / Q.z(), xn(k, 1), 1e-14);
  }
}

TEST(MapSearch, WarpedTemplateOfTheIdentityIsTheTilesCentre) {
  std::vector<float> tiles(2 * kTile * kTile);
  for (std::size_t k = 0; k < tiles.size(); ++k) tiles[k] = float(k % 997);
  BorderedPatch P;
  ASSERT_TRUE(warpedTemplate(tiles.data(), 2, Eigen::Matrix2d::Identity(), 0, &P));
  for (int i = 0; i < kBorderedPatch; ++i)
    for (int j = 0; j < kBorderedPatch; ++j) EXPECT_EQ(P(i, j), tiles[(11 + i) * kTile + 11 + j]);
  // At level 1 with A = I the footprint is 2 level-0 px per template px: read from tile level 1.
  ASSERT_TRUE(warpedTemplate(tiles.data(), 2, Eigen::Matrix2d::Identity(), 1, &P));
  EXPECT_EQ(P(0, 0), tiles[(kTile + 11) * kTile + 11]);
  // Shrunk 5 times (A^-1 = 5 I) with one tile level: the samples reach 22.5 px from the tile's centre.
  EXPECT_FALSE(warpedTemplate(tiles.data(), 1, 0.2 * Eigen::Matrix2d::Identity(), 0, &P));
}

TEST(MapSearch, FindsAPointAtItsPixel) {
  const Scene sc;
  const Eigen::Vector2d px(70.0, 50.0);
  const std::vector<float> tiles = sc.tiles(px);
  const MapPointFound f = searchMapPoint(sc.pyramid, query(tiles, px, px + Eigen::Vector2d(1.2, -0.8)), settings(1));
  ASSERT_TRUE(f.found);
  EXPECT_LT((f.px - px).norm(), 0.05);
}

TEST(MapSearch, AFarPredictionIsFoundThroughTheLevelAbove) {
  // 4.2 px off: the level-0 alignment alone does not reach the point, the pass one level up does.
  const Scene sc;
  const Eigen::Vector2d px(60.0, 52.0), predicted = px + Eigen::Vector2d(3.8, -1.9);
  const std::vector<float> tiles = sc.tiles(px);
  EXPECT_FALSE(searchMapPoint(sc.pyramid, query(tiles, px, predicted), settings(0)).found);
  const MapPointFound f = searchMapPoint(sc.pyramid, query(tiles, px, predicted), settings(1));
  ASSERT_TRUE(f.found);
  EXPECT_LT((f.px - px).norm(), 0.05);
}

TEST(MapSearch, ReferenceTilesAreTheLevelsAroundThePixel) {
  // At a pixel half-way between pixels the level-0 tile's samples are pixels (the tile's centre lies
  // between its samples), the border repeated beyond it; the scene's own tiles (bilinear in float) agree.
  const Scene sc;
  const Eigen::Vector2d px(70.5, 50.5);
  std::vector<float> tiles(2 * kTile * kTile);
  referenceTiles(sc.pyramid, px, tiles.data());
  EXPECT_EQ(tiles[0], sc.level[0][35 * Scene::kW + 55]);  // tile pixel (0, 0): px - 15.5
  EXPECT_EQ(tiles[16 * kTile + 16], sc.level[0][51 * Scene::kW + 71]);
  const std::vector<float> ref = sc.tiles(px);
  for (std::size_t k = 0; k < tiles.size(); ++k) EXPECT_NEAR(tiles[k], ref[k], 1e-3);
  referenceTiles(sc.pyramid, Eigen::Vector2d(0.0, 0.0), tiles.data());
  EXPECT_EQ(tiles[0], sc.level[0][0]);  // beyond the corner: the corner
  const BorderedPatch P = borderedPatchAt(sc.pyramid[0], Eigen::Vector2d(70.5, 50.5));
  EXPECT_EQ(P(0, 0), sc.level[0][(50 - 4) * Scene::kW + 70 - 4]);
}

TEST(MapSearch, BadPointsAreNotFound) {
  const Scene sc;
  const Eigen::Vector2d px(70.0, 50.0);
  const std::vector<float> tiles = sc.tiles(px);
  // A neighbour behind the camera (NaN projection).
  MapPointQuery q = query(tiles, px, px);
  q.neighbour_px(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(searchMapPoint(sc.pyramid, q, settings(1)).found);
  // A textureless reference patch.
  const std::vector<float> flat(2 * kTile * kTile, 128.0f);
  EXPECT_FALSE(searchMapPoint(sc.pyramid, query(flat, px, px), settings(1)).found);
  // On the image border: the patch would leave the image.
  for (const Eigen::Vector2d& b : {Eigen::Vector2d(2.0, 50.0), Eigen::Vector2d(70.0, 118.0), Eigen::Vector2d(159.0, 0.0)}) {
    const std::vector<float> t = sc.tiles(b);
    EXPECT_FALSE(searchMapPoint(sc.pyramid, query(t, b, b), settings(1)).found) << b.transpose();
  }
  // Found, but farther from the prediction than max_shift_px.
  MapSearchSettings s = settings(1);
  s.max_shift_px = 1.0;
  EXPECT_FALSE(searchMapPoint(sc.pyramid, query(tiles, px, px + Eigen::Vector2d(1.2, -0.8)), s).found);
  // A prediction that is not finite.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(searchMapPoint(sc.pyramid, query(tiles, px, Eigen::Vector2d(nan, nan)), settings(1)).found);
}

}  // namespace
}  // namespace previo
