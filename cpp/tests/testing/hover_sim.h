// A small simulated keyframe problem for the back-end tests: a hovering, slowly moving body under a
// ceiling of landmarks, zero-order-hold IMU (so the preintegrated factors are exact at the truth).
#pragma once
#include <random>
#include <utility>
#include <vector>

#include "previo/imu/preintegrated_imu.h"
#include "previo/vision/projection.h"

namespace previo::testing {

struct Sim {
  ImuParams params{1.7e-4, 2.0e-3, 1.9e-5, 3.0e-3};
  std::vector<KeyframeState> truth;
  std::vector<PreintegratedImu> pims;     // pims[k]: keyframe k -> k + 1, at zero bias
  std::vector<Vec3> points;
  std::vector<std::vector<std::pair<int, Vec2>>> obs;  // per keyframe
};

// Hovering, slowly moving body (camera = body, looking along body z = world z up) under a ceiling of
// landmarks; noise-free unless pixel_noise > 0.
inline Sim simulate(int K, int L, double pixel_noise, unsigned seed = 3) {
  Sim s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  KeyframeState x;
  x.nav.v = Vec3(0.3, 0.1, 0.0);
  s.truth.push_back(x);
  for (int k = 0; k + 1 < K; ++k) {
    PreintegratedImu pim(s.params);
    const Vec3 w(0.2 * n(rng), 0.2 * n(rng), 0.3 * n(rng));
    const Vec3 a_W(0.5 * n(rng), 0.5 * n(rng), 0.2 * n(rng));
    NavState cur = s.truth.back().nav;
    for (int j = 0; j < 20; ++j) {
      const Vec3 acc = cur.R.transpose() * (a_W - s.params.gravityVector());
      pim.integrate(acc, w, 0.005);
      PreintegratedImu one(s.params);
      one.integrate(acc, w, 0.005);
      cur = one.predict(cur, Vec3::Zero(), Vec3::Zero());
    }
    s.pims.push_back(pim);
    s.truth.emplace_back(pim.predict(s.truth.back().nav, Vec3::Zero(), Vec3::Zero()), Vec3::Zero(), Vec3::Zero());
  }
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  for (int l = 0; l < L; ++l) s.points.emplace_back(u(rng), u(rng), 5.0 + 0.5 * u(rng));
  s.obs.resize(K);
  for (int k = 0; k < K; ++k)
    for (int l = 0; l < L; ++l) {
      const Vec3 pc = pointInCamera(s.truth[k].nav, CameraExtrinsics(), s.points[l]);
      const Vec2 uv(pc.x() / pc.z(), pc.y() / pc.z());
      if (pc.z() > 0.5 && uv.cwiseAbs().maxCoeff() < 1.0)
        s.obs[k].emplace_back(l, uv + Vec2(n(rng), n(rng)) * pixel_noise / 460.0);
    }
  return s;
}

inline Mat15 priorCov() {
  Vec15 d;
  d << Vec3::Constant(1e-6), Vec3::Constant(1e-6), Vec3::Constant(1e-4), Vec3::Constant(1e-4), Vec3::Constant(1e-6);
  return d.asDiagonal();
}

}  // namespace previo::testing
