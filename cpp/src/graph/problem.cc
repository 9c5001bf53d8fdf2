#include "previo/graph/problem.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "previo/graph/prior_factor.h"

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

Problem::Problem(const VisionOptions& vision) : vision_(vision) {
  if (!(vision.sigma > 0.0)) throw std::invalid_argument("VisionOptions.sigma must be > 0");
}

int Problem::addKeyframe(const KeyframeState& x) {
  states_.push_back(x);
  return numKeyframes() - 1;
}

void Problem::addFactor(std::shared_ptr<KeyframeFactor> f) {
  if (!f) throw std::invalid_argument("Problem::addFactor: null factor");
  for (int k : f->keys())
    if (k < 0 || k >= numKeyframes())
      throw std::invalid_argument("Problem::addFactor: keyframe " + std::to_string(k) + " does not exist (" +
                                  std::to_string(numKeyframes()) + " keyframes)");
  factors_.push_back(std::move(f));
}

void Problem::addObservation(int id, int kf, const Vec2& uv) {
  if (kf < 0 || kf >= numKeyframes())
    throw std::invalid_argument("Problem::addObservation: landmark " + std::to_string(id) + ": keyframe " +
                                std::to_string(kf) + " does not exist");
  if (!uv.allFinite())
    throw std::invalid_argument("Problem::addObservation: landmark " + std::to_string(id) + ": non-finite uv");
  auto& obs = landmarks_[id].obs;
  auto it = std::lower_bound(obs.begin(), obs.end(), kf,
                             [](const Observation& o, int k) { return o.keyframe < k; });
  if (it != obs.end() && it->keyframe == kf)
    throw std::invalid_argument("Problem::addObservation: landmark " + std::to_string(id) +
                                " observed twice in keyframe " + std::to_string(kf));
  obs.insert(it, Observation{kf, uv});
}

void Problem::setLandmarkPoint(int id, const Vec3& p) {
  if (!p.allFinite()) throw std::invalid_argument("Problem::setLandmarkPoint: non-finite point");
  Landmark& l = landmarks_[id];
  l.point = p;
  l.has_point = true;
}

void Problem::setLinearPrior(const LinearPrior& p) {
  if (p.keys.size() != p.linearization.size() || p.S.cols() != 15 * static_cast<long>(p.keys.size()) ||
      p.S.rows() != p.r0.size())
    throw std::invalid_argument("Problem::setLinearPrior: inconsistent sizes");
  for (int k : p.keys)
    if (k < 0 || k >= numKeyframes()) throw std::invalid_argument("Problem::setLinearPrior: unknown keyframe");
  prior_ = std::make_shared<LinearPrior>(p);
}

bool Problem::triangulateLandmark(Landmark* l) const {
  std::vector<const NavState*> poses;
  std::vector<Vec2> uv;
  for (const Observation& o : l->obs) {
    poses.push_back(&states_[o.keyframe].nav);
    uv.push_back(o.uv);
  }
  Vec3 p;
  const TriangulationStatus s =
      triangulate(poses, uv, vision_.camera, vision_.triangulation, &p, l->has_point ? &l->point : nullptr);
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

double Problem::keyframeFactorCost() const {
  double c = 0.0;
  const KeyframeState* xs[8];
  for (const auto& f : factors_) {
    for (std::size_t k = 0; k < f->keys().size(); ++k) xs[k] = &states_[f->keys()[k]];
    c += 0.5 * f->residual(xs).squaredNorm();
  }
  return c;
}

double Problem::visionCost(const Landmark& l) const {
  if (l.status != LandmarkStatus::kActive) return 0.0;
  const double w = 1.0 / vision_.sigma;
  double c = 0.0;
  Projection pr;
  for (const Observation& o : l.obs) {
    if (!project(states_[o.keyframe].nav, vision_.camera, l.point, o.uv, vision_.triangulation.min_depth, &pr,
                 false))
      return std::numeric_limits<double>::infinity();
    c += 0.5 * vision_.loss.rho((w * w) * pr.r.squaredNorm());
  }
  return c;
}

double Problem::priorCost() const {
  if (!prior_) return 0.0;
  Eigen::VectorXd r = prior_->r0;
  for (std::size_t k = 0; k < prior_->keys.size(); ++k)
    r.noalias() += prior_->S.middleCols(15 * k, 15) * prior_->linearization[k].local(states_[prior_->keys[k]]);
  return 0.5 * r.squaredNorm();
}

double Problem::cost() const {
  double c = keyframeFactorCost() + priorCost();
  for (const auto& kv : landmarks_) c += visionCost(kv.second);
  return c;
}

void linearizePrior(const LinearPrior& p, const std::vector<KeyframeState>& states, Eigen::VectorXd* r,
                    Eigen::MatrixXd* J) {
  *r = p.r0;
  J->resize(p.S.rows(), p.S.cols());
  for (std::size_t k = 0; k < p.keys.size(); ++k) {
    const KeyframeState& x = states[p.keys[k]];
    r->noalias() += p.S.middleCols(15 * k, 15) * p.linearization[k].local(x);
    J->middleCols(15 * k, 15).noalias() = p.S.middleCols(15 * k, 15) * localJacobian(p.linearization[k], x);
  }
}

}  // namespace previo
