// Noise-free windows for the init tests, built straight from eq. (9) on an analytic motion:
// p(t) = p0 + v0 t + c2 t^2 + c3 t^3, R(t) = R0 Exp(w1 t + w2 t^2).
#pragma once
#include <vector>

#include "previo/geometry/so3.h"
#include "previo/init/init_window.h"

namespace previo::testing {

struct InitTruth {
  Vec3 G, V;
  std::vector<Vec3> F;  // body frame at t_1
};

struct AnalyticMotion {
  Mat3 R0 = Mat3::Identity();
  Vec3 p0{0.5, 0.5, 0.5}, v0{0.1, 0.1, 0.1}, c2{0.4, -0.3, 0.2}, c3{0.5, 0.8, -0.6};
  Vec3 w1{0.3, -0.2, 0.4}, w2{0.2, 0.1, -0.3};
  std::vector<Vec3> features{Vec3(0, 0, 0), Vec3(2, 0, 1), Vec3(-1, 2, 0.5), Vec3(1, -1.5, 2)};
  double g = 9.81;

  Vec3 p(double t) const { return p0 + v0 * t + c2 * t * t + c3 * t * t * t; }
  Mat3 R(double t) const { return R0 * expSO3(w1 * t + w2 * t * t); }

  InitWindow window(int n_frames, int n_features, double dt, const CameraExtrinsics& cam = {}) const {
    const Vec3 gw(0, 0, -g);
    InitWindow w;
    for (int j = 0; j < n_frames; ++j) {
      const double t = j * dt;
      InitFrame f;
      f.t = t;
      f.R = R(0).transpose() * R(t);
      f.S = R(0).transpose() * (p(t) - p(0) - v0 * t - 0.5 * gw * t * t);
      for (int i = 0; i < n_features; ++i)
        f.bearings.push_back((cam.R_BC.transpose() * (R(t).transpose() * (features[i] - p(t)) - cam.t_BC)).normalized());
      w.frames.push_back(f);
    }
    return w;
  }

  InitTruth truth(int n_features) const {
    InitTruth tr;
    tr.G = R(0).transpose() * Vec3(0, 0, -g);
    tr.V = R(0).transpose() * v0;
    for (int i = 0; i < n_features; ++i) tr.F.push_back(R(0).transpose() * (features[i] - p(0)));
    return tr;
  }
};

}  // namespace previo::testing
