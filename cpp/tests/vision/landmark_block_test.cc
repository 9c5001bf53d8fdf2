// The landmark models of vision/landmark_block.h: linearize() and cost() follow one whitened, robust
// path, so the blocks' gradients g_p and g_l are the gradient of cost() (IRLS: sqrt(rho') J^T sqrt(rho') r
// = rho' J^T r = d/dx 1/2 rho(|r|^2)), checked by central differences over the pose tangents and the
// point; a re-triangulated (structureless) point is the minimizer of that cost.
#include "previo/vision/landmark_block.h"

#include <gtest/gtest.h>

#include <random>

#include "../testing/numerical.h"

namespace previo {
namespace {

struct Scene {
  VisionOptions vo;
  std::vector<KeyframeState> states;
  Landmark l;
};

// Three keyframes looking along +x of the world at a point ~4 m away; measurements 3 px off (sigma 1 px,
// so the Cauchy weights at c = 3 are well below 1); `depth`: the middle view measures a depth.
Scene scene(VisionModel model, bool depth) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  Scene s;
  s.vo.model = model;
  Mat3 R_BC;  // optical axis z_C along the body's x, then a small rotation
  R_BC << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  s.vo.camera = CameraExtrinsics{R_BC * expSO3(Vec3(0.01, -0.02, 0.03)), Vec3(0.03, -0.01, 0.02)};
  const Vec3 p_W(4.0, 0.3, -0.2);
  for (int k = 0; k < 3; ++k) {
    const NavState x(expSO3(Vec3(0.02 * k, -0.03, 0.05 * k)), Vec3(0.0, 0.4 * k, 0.1 * k), Vec3::Zero());
    s.states.emplace_back(x, Vec3::Zero(), Vec3::Zero());
    const Vec3 pc = pointInCamera(x, s.vo.camera, p_W);
    Observation o{k, Vec2(pc.x() / pc.z(), pc.y() / pc.z()) + 3.0 * s.vo.sigma * Vec2(n(rng), n(rng))};
    if (depth && k == 1) o.depth = pc.z() + 2.0 * s.vo.depth_sigma;
    s.l.obs.push_back(o);
  }
  s.l.point = p_W + Vec3(0.02, -0.01, 0.03);
  s.l.has_point = true;
  return s;
}

void expectGradientOfCost(Scene s) {
  const LandmarkBlock& m = LandmarkBlock::of(s.vo, s.l);
  ASSERT_TRUE(m.activate(s.vo, s.states, &s.l));
  std::vector<Mat6> Hpp(3);
  std::vector<Vec6> gp(3);
  std::vector<Mat63> Hpl(3);
  LandmarkBlocks b{Hpp.data(), gp.data(), Hpl.data()};
  const double c = m.linearize(s.vo, s.states, s.l, &b);
  EXPECT_NEAR(c, m.cost(s.vo, s.states, s.l, s.l.point), 1e-12 * c);
  using V1 = Eigen::Matrix<double, 1, 1>;
  for (int k = 0; k < 3; ++k) {
    const auto g = testing::numericalJacobian<1, 6>([&](const Vec6& d) -> V1 {
      std::vector<KeyframeState> xs = s.states;
      Vec15 t = Vec15::Zero();
      t.head<6>() = d;
      xs[k] = xs[k].retract(t);
      return V1(m.cost(s.vo, xs, s.l, s.l.point));
    });
    EXPECT_LT((g.transpose() - gp[k]).norm(), 1e-6 * gp[k].norm()) << "keyframe " << k;
    EXPECT_LT((Hpp[k] - Hpp[k].transpose()).norm(), 1e-12 * Hpp[k].norm());
  }
  const auto gl = testing::numericalJacobian<1, 3>(
      [&](const Vec3& d) -> V1 { return V1(m.cost(s.vo, s.states, s.l, s.l.point + d)); });
  EXPECT_LT((gl.transpose() - b.g_l).norm(), 1e-6 * b.g_l.norm());
}

TEST(LandmarkBlock, ProjectionGradientsAreTheGradientOfItsCost) {
  expectGradientOfCost(scene(VisionModel::kLandmark, false));
}

TEST(LandmarkBlock, RgbdGradientsAreTheGradientOfItsCost) {
  const Scene s = scene(VisionModel::kLandmark, true);
  EXPECT_NE(dynamic_cast<const RgbdLandmark*>(&LandmarkBlock::of(s.vo, s.l)), nullptr);
  expectGradientOfCost(s);
}

TEST(LandmarkBlock, StructurelessPointMinimizesItsCostAndIsNoVariable) {
  Scene s = scene(VisionModel::kStructureless, false);
  const LandmarkBlock& m = LandmarkBlock::of(s.vo, s.l);
  EXPECT_FALSE(m.isVariable());
  s.l.has_point = false;  // triangulated from scratch: linear solution, then Gauss-Newton
  ASSERT_TRUE(m.activate(s.vo, s.states, &s.l));
  std::vector<Mat6> Hpp(3);
  std::vector<Vec6> gp(3);
  std::vector<Mat63> Hpl(3);
  LandmarkBlocks b{Hpp.data(), gp.data(), Hpl.data()};
  m.linearize(s.vo, s.states, s.l, &b);
  // E^T r = 0 at the re-triangulated point: its Gauss-Newton step is below 10 um (the point is 4 m away).
  EXPECT_LT(b.H_ll.ldlt().solve(b.g_l).norm(), 1e-5) << b.H_ll.ldlt().solve(b.g_l).norm();
  // backSubstitute re-triangulates (dl unused): at the same states the point stays within 0.1 mm (the
  // IRLS iterations of activate() stop short of the exact minimizer); at stepped states it lowers the cost.
  Vec3 p;
  ASSERT_TRUE(m.backSubstitute(s.vo, s.states, s.l, Vec3(1.0, 1.0, 1.0), &p));
  EXPECT_LT((p - s.l.point).norm(), 1e-4);
  EXPECT_LE(m.cost(s.vo, s.states, s.l, p), m.cost(s.vo, s.states, s.l, s.l.point));
  std::vector<KeyframeState> stepped = s.states;
  stepped[2].nav.p += Vec3(0.0, 0.02, -0.01);
  ASSERT_TRUE(m.backSubstitute(s.vo, stepped, s.l, Vec3::Zero(), &p));
  EXPECT_LT(m.cost(s.vo, stepped, s.l, p), 0.9 * m.cost(s.vo, stepped, s.l, s.l.point));
  s.l.obs[1].depth = 2.0;  // a depth needs the landmark model
  EXPECT_THROW(LandmarkBlock::of(s.vo, s.l), std::invalid_argument);
}

}  // namespace
}  // namespace previo
