#include "previo/graph/problem.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "previo/graph/prior_factor.h"
#include "previo/linalg/dense_decompositions.h"
#include "previo/vision/landmark_block.h"

namespace previo {

Problem::Problem(const VisionOptions& vision) : vision_(vision) {
  if (!(vision.sigma > 0.0)) throw std::invalid_argument("VisionOptions.sigma must be > 0");
  if (!(vision.depth_sigma > 0.0)) throw std::invalid_argument("VisionOptions.depth_sigma must be > 0");
}

int Problem::addKeyframe(const KeyframeState& x) {
  states_.push_back(x);
  return numKeyframes() - 1;
}

void Problem::addFactor(std::shared_ptr<KeyframeFactor> f) {
  if (!f) throw std::invalid_argument("Problem::addFactor: null factor");
  if (f->keys().empty() || f->keys().size() > static_cast<std::size_t>(kFactorMaxKeys))
    throw std::invalid_argument("Problem::addFactor: a factor has " + std::to_string(f->keys().size()) +
                                " keys (1 to kFactorMaxKeys = " + std::to_string(kFactorMaxKeys) + ")");
  if (f->dim() < 1 || f->dim() > kFactorMaxRows)
    throw std::invalid_argument("Problem::addFactor: a factor has " + std::to_string(f->dim()) +
                                " rows (1 to kFactorMaxRows = " + std::to_string(kFactorMaxRows) + ")");
  for (int k : f->keys())
    if (k < 0 || k >= numKeyframes())
      throw std::invalid_argument("Problem::addFactor: keyframe " + std::to_string(k) + " does not exist (" +
                                  std::to_string(numKeyframes()) + " keyframes)");
  factors_.push_back(std::move(f));
}

void Problem::addObservation(int id, int kf, const Vec2& uv, const Mat2& W) {
  if (kf < 0 || kf >= numKeyframes())
    throw std::invalid_argument("Problem::addObservation: landmark " + std::to_string(id) + ": keyframe " +
                                std::to_string(kf) + " does not exist");
  if (!uv.allFinite())
    throw std::invalid_argument("Problem::addObservation: landmark " + std::to_string(id) + ": non-finite uv");
  if (!W.allFinite() || !(std::abs(W.determinant()) > 1e-12))
    throw std::invalid_argument("Problem::addObservation: landmark " + std::to_string(id) +
                                ": whitening W is not finite and invertible");
  auto& obs = landmarks_[id].obs;
  auto it = std::lower_bound(obs.begin(), obs.end(), kf,
                             [](const Observation& o, int k) { return o.keyframe < k; });
  if (it != obs.end() && it->keyframe == kf)
    throw std::invalid_argument("Problem::addObservation: landmark " + std::to_string(id) +
                                " observed twice in keyframe " + std::to_string(kf));
  obs.insert(it, Observation{kf, uv, W});
}

void Problem::addObservation(int id, int kf, const Vec2& uv, double depth) {
  const std::string who =
      "Problem::addObservation: landmark " + std::to_string(id) + ", keyframe " + std::to_string(kf);
  if (!std::isfinite(depth) || !(depth > 0.0))
    throw std::invalid_argument(who + ": depth must be finite and > 0, got " + std::to_string(depth));
  if (vision_.model == VisionModel::kStructureless)
    throw std::invalid_argument(who + ": depth needs VisionModel::kLandmark (structureless has no depth row)");
  addObservation(id, kf, uv);
  auto& obs = landmarks_[id].obs;
  auto it = std::lower_bound(obs.begin(), obs.end(), kf, [](const Observation& o, int k) { return o.keyframe < k; });
  it->depth = depth;
}

void Problem::setLandmarkPoint(int id, const Vec3& p) {
  if (!p.allFinite()) throw std::invalid_argument("Problem::setLandmarkPoint: non-finite point");
  Landmark& l = landmarks_[id];
  l.point = p;
  l.has_point = true;
}

void Problem::setLinearPrior(const LinearPrior& p) { setLinearPrior(std::make_shared<const LinearPrior>(p)); }

void Problem::setLinearPrior(std::shared_ptr<const LinearPrior> prior) {
  const LinearPrior& p = *prior;
  const long n = 15 * static_cast<long>(p.keys.size());
  if (p.keys.size() != p.linearization.size() || p.H.rows() != n || p.H.cols() != n || p.b.size() != n)
    throw std::invalid_argument("Problem::setLinearPrior: inconsistent sizes");
  for (int k : p.keys)
    if (k < 0 || k >= numKeyframes()) throw std::invalid_argument("Problem::setLinearPrior: unknown keyframe");
  prior_ = std::move(prior);
}

bool Problem::triangulateLandmark(Landmark* l) const { return previo::triangulateLandmark(vision_, states_, l); }

double Problem::keyframeFactorCost() const {
  double c = 0.0;
  const KeyframeState* xs[kFactorMaxKeys];
  for (const auto& f : factors_) {
    for (std::size_t k = 0; k < f->keys().size(); ++k) xs[k] = &states_[f->keys()[k]];
    c += 0.5 * f->residual(xs).squaredNorm();
  }
  return c;
}

double Problem::visionCost(const Landmark& l) const {
  if (l.status != LandmarkStatus::kActive) return 0.0;
  return LandmarkBlock::of(vision_, l).cost(vision_, states_, l, l.point);
}

double Problem::priorCost() const {
  if (!prior_) return 0.0;
  Eigen::VectorXd d(prior_->b.size());
  for (std::size_t k = 0; k < prior_->keys.size(); ++k)
    d.segment<15>(15 * k) = prior_->linearization[k].local(states_[prior_->keys[k]]);
  return 0.5 * d.dot(prior_->H * d) + prior_->b.dot(d);
}

double Problem::cost() const {
  double c = keyframeFactorCost() + priorCost();
  for (const auto& kv : landmarks_) c += visionCost(kv.second);
  return c;
}

namespace {
// J_a^T M J_c for two local Jacobians, which differ from the identity only in their rotation and position
// blocks (graph/prior_factor.h localJacobian): the three-row and three-column strips of those blocks, in
// O(15^2 * 6) instead of the O(15^3) of the two full products.
Mat15 localCongruence(const Mat15& Ja, const Mat15& M, const Mat15& Jc) {
  Mat15 T = M;
  for (int s = 0; s < 6; s += 3) T.middleRows<3>(s) = Ja.block<3, 3>(s, s).transpose().lazyProduct(M.middleRows<3>(s));
  Mat15 B = T;
  for (int s = 0; s < 6; s += 3) B.middleCols<3>(s) = T.middleCols<3>(s).lazyProduct(Jc.block<3, 3>(s, s));
  return B;
}
}  // namespace

// The test leaves out the rows (and columns) that are exactly zero, most of the velocity and bias rows
// of keyframes tied to the oldest one by landmarks alone: the LDL^T pivots them last (it orders by the
// diagonal's magnitude) with pivots exactly zero, which pass the test, and they take no part in the other
// pivots; so the test is the same (up to round-off in the pivots) on the rest, 40-50 % of the rows on the
// figure-eight of bench/bench_pipeline.py.
void projectPositiveSemidefinite(LinearPrior* pr) {
  std::vector<int> nonzero;
  for (int i = 0; i < pr->H.rows(); ++i)
    if (!(pr->H.row(i).array() == 0.0).all()) nonzero.push_back(i);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(Eigen::MatrixXd(pr->H(nonzero, nonzero)));
  const Eigen::VectorXd D = ldlt.vectorD();
  // (Eigen's LDLT reports NumericalIssue for exactly semi-definite matrices too: the pivots decide.)
  if (D.size() > 0 && D.allFinite() && D.minCoeff() > -1e-9 * D.cwiseAbs().maxCoeff()) return;
  const linalg::SymmetricEigen es = linalg::symmetricEigen(pr->H);
  const Eigen::VectorXd& l = es.values;
  const Eigen::MatrixXd& U = es.vectors;
  const Eigen::VectorXd keep = (l.array() > 1e-12 * l.cwiseAbs().maxCoeff()).cast<double>();
  pr->H = U * (l.cwiseProduct(keep)).asDiagonal() * U.transpose();
  pr->b = U * keep.asDiagonal() * (U.transpose() * pr->b);
}


double linearizePrior(const LinearPrior& p, const std::vector<KeyframeState>& states, Eigen::MatrixXd* H,
                      Eigen::VectorXd* g) {
  const std::size_t n = p.keys.size();
  Eigen::VectorXd d(15 * n);
  std::vector<Mat15> J(n);
  for (std::size_t k = 0; k < n; ++k) {
    const KeyframeState& x = states[p.keys[k]];
    d.segment<15>(15 * k) = p.linearization[k].local(x);
    J[k] = localJacobian(p.linearization[k], x);
  }
  const Eigen::VectorXd grad_d = p.H * d + p.b;
  g->resize(15 * n);
  H->resize(15 * n, 15 * n);
  for (std::size_t a = 0; a < n; ++a) {
    g->segment<15>(15 * a).noalias() = J[a].transpose() * grad_d.segment<15>(15 * a);
    for (std::size_t c = a; c < n; ++c) {
      const Mat15 B = localCongruence(J[a], p.H.block<15, 15>(15 * a, 15 * c), J[c]);
      H->block<15, 15>(15 * a, 15 * c) = B;
      H->block<15, 15>(15 * c, 15 * a) = B.transpose();
    }
  }
  return 0.5 * d.dot(p.H * d) + p.b.dot(d);
}

}  // namespace previo
