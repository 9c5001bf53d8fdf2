#include "previo/vision/landmark.h"

#include <algorithm>

namespace previo {

const char* toString(LandmarkStatus s) {
  switch (s) {
    case LandmarkStatus::kActive: return "active";
    case LandmarkStatus::kTooFewViews: return "too few views";
    case LandmarkStatus::kDegenerate: return "degenerate (low parallax / at infinity)";
    case LandmarkStatus::kBehindCamera: return "behind camera";
  }
  return "?";
}

bool triangulateLandmark(const VisionOptions& vo, const std::vector<KeyframeState>& states, Landmark* l) {
  thread_local std::vector<const NavState*> poses;  // reused: this runs per landmark per linearization
  thread_local std::vector<Vec2> uv;
  thread_local std::vector<Mat2> W;
  poses.clear();
  uv.clear();
  W.clear();
  for (const Observation& o : l->obs) {
    poses.push_back(&states[o.keyframe].nav);
    uv.push_back(o.uv);
    W.push_back(o.W);
  }
  Vec3 p;
  TriangulationOptions opt = vo.triangulation;
  if (l->has_point) opt.gauss_newton_iterations = std::min(opt.gauss_newton_iterations, 3);  // warm start
  const TriangulationStatus s =
      triangulate(poses, uv, vo.camera, opt, &p, l->has_point ? &l->point : nullptr, vo.loss, vo.sigma, &W);
  switch (s) {
    case TriangulationStatus::kOk:
      l->point = p;
      l->has_point = true;
      l->status = LandmarkStatus::kActive;
      return true;
    case TriangulationStatus::kTooFewViews: l->status = LandmarkStatus::kTooFewViews; break;
    case TriangulationStatus::kDegenerate: l->status = LandmarkStatus::kDegenerate; break;
    case TriangulationStatus::kBehindCamera: l->status = LandmarkStatus::kBehindCamera; break;
  }
  return false;
}

}  // namespace previo
