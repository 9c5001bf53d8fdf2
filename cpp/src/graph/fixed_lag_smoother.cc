#include "previo/graph/fixed_lag_smoother.h"

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "previo/graph/keyframe_observations.h"
#include "previo/graph/prior_factor.h"
#include "previo/imu/bias_factor.h"
#include "previo/vision/projection.h"

namespace previo {

namespace {
bool finiteState(const KeyframeState& x) {
  return x.nav.R.allFinite() && x.nav.p.allFinite() && x.nav.v.allFinite() && x.ba.allFinite() && x.bg.allFinite();
}
void checkObservations(const std::vector<std::pair<int, Vec2>>& obs, const std::vector<Mat2>& whitening) {
  checkKeyframeObservations("FixedLagSmoother", obs, whitening);
}
}  // namespace

FixedLagSmoother::FixedLagSmoother(const VisionOptions& vision, const FixedLagOptions& options)
    : vision_(vision), opt_(options) {
  if (options.window < 2) throw std::invalid_argument("FixedLagOptions.window must be >= 2");
  if (!(options.initial_span_s >= 0.0)) throw std::invalid_argument("FixedLagOptions.initial_span_s must be >= 0");
}

void FixedLagSmoother::addTrackObservations(int keyframe_id, const std::vector<std::pair<int, Vec2>>& obs,
                                            const std::vector<Mat2>& whitening) {
  for (std::size_t k = 0; k < obs.size(); ++k)
    tracks_[obs[k].first].push_back({keyframe_id, obs[k].second, whitening.empty() ? Mat2::Identity() : whitening[k]});
}

void FixedLagSmoother::initialize(double t, const KeyframeState& x0, const Mat15& cov,
                                  const std::vector<std::pair<int, Vec2>>& obs, const std::vector<Mat2>& whitening) {
  Eigen::LLT<Mat15> llt(cov);
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument("FixedLagSmoother::initialize: prior covariance is not positive definite");
  if (!finiteState(x0)) throw std::invalid_argument("FixedLagSmoother::initialize: non-finite state");
  checkObservations(obs, whitening);
  window_.clear();
  edges_.clear();
  tracks_.clear();
  points_.clear();
  done_.clear();
  causal_.clear();
  stationary_.clear();
  next_id_ = 0;
  grown_ = false;
  window_.push_back({next_id_++, t, x0});
  causal_.push_back(window_.back());
  addTrackObservations(window_.back().id, obs, whitening);
  setPrior(LinearPrior{{0}, {x0}, Eigen::MatrixXd(llt.solve(Mat15::Identity())), Eigen::VectorXd::Zero(15)});
  have_latest_cov_ = false;
}

void FixedLagSmoother::setPrior(LinearPrior prior) {
  prior_ = std::move(prior);
  window_prior_.reset();
}

Problem FixedLagSmoother::buildProblem(bool only_oldest) const {
  Problem p(vision_);
  const int id0 = window_.front().id;
  for (const auto& e : window_) p.addKeyframe(e.x);
  const std::size_t nedges = only_oldest ? std::min<std::size_t>(1, edges_.size()) : edges_.size();
  for (std::size_t k = 0; k < nedges; ++k) {
    const std::vector<int> keys{static_cast<int>(k), static_cast<int>(k + 1)};
    p.addFactor(edges_[k].imu->cloneWithKeys(keys));
    p.addFactor(edges_[k].bias->cloneWithKeys(keys));
  }
  if (!window_prior_) {
    auto pr = std::make_shared<LinearPrior>(prior_);
    for (int& k : pr->keys) k -= id0;
    window_prior_ = std::move(pr);
  }
  p.setLinearPrior(window_prior_);
  const KeyframeState at_rest;  // v = 0 (only the velocity rows of the factor are used)
  const int nkeys = only_oldest ? 1 : static_cast<int>(window_.size());
  for (int k = 0; k < nkeys; ++k)
    if (stationary_.count(window_[k].id))
      p.addFactor(std::make_shared<PriorFactor>(PriorFactor::velocity(k, at_rest, opt_.zero_velocity_sigma)));
  for (const auto& kv : tracks_) {
    // Marginalization takes the oldest keyframe's landmarks only when they leave with it.
    if (only_oldest && (!opt_.marginalize_landmarks || kv.second.front().keyframe_id != id0)) continue;
    for (const auto& o : kv.second) p.addObservation(kv.first, o.keyframe_id - id0, o.uv, o.W);
    auto it = points_.find(kv.first);
    if (it != points_.end()) p.setLandmarkPoint(kv.first, it->second);
  }
  return p;
}

FixedLagUpdate FixedLagSmoother::addKeyframe(double t, const PreintegratedImu& pim,
                                             const std::vector<std::pair<int, Vec2>>& obs,
                                             const std::vector<Mat2>& whitening, bool stationary) {
  if (window_.empty()) throw std::logic_error("FixedLagSmoother::addKeyframe before initialize()");
  if (!(t > window_.back().t))
    throw std::invalid_argument("FixedLagSmoother::addKeyframe: time " + std::to_string(t) +
                                " is not after the previous keyframe's " + std::to_string(window_.back().t));
  if (!(pim.deltaT() > 0.0)) throw std::invalid_argument("FixedLagSmoother::addKeyframe: empty preintegration");
  checkObservations(obs, whitening);
  FixedLagUpdate up;
  const KeyframeState& prev = window_.back().x;
  const KeyframeState predicted(pim.predict(prev.nav, prev.ba, prev.bg), prev.ba, prev.bg);
  const int id = next_id_++;
  window_.push_back({id, t, predicted});
  edges_.push_back({std::make_shared<ImuFactor>(0, 1, pim),
                    std::make_shared<BiasRandomWalkFactor>(0, 1, pim.deltaT(), pim.params())});
  addTrackObservations(id, obs, whitening);
  if (stationary) stationary_.insert(id);

  const bool solved = solveWindow(predicted, &up);
  causal_.push_back(window_.back());
  if (!solved) return up;
  grown_ = grown_ || window_.back().t - window_.front().t >= opt_.initial_span_s;
  if (grown_ && static_cast<int>(window_.size()) > opt_.window) {
    const auto t0 = std::chrono::steady_clock::now();
    while (static_cast<int>(window_.size()) > opt_.window) marginalizeOldest();
    up.marginalize_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return up;
}

bool FixedLagSmoother::solveWindow(const KeyframeState& fallback, FixedLagUpdate* up) {
  Problem p = buildProblem(false);
  up->report = solve(p, opt_.solver);
  bool diverged = up->report.status == SolveStatus::kFailed;
  for (int k = 0; k < p.numKeyframes() && !diverged; ++k)
    diverged = !finiteState(p.state(k)) || p.state(k).nav.v.norm() > opt_.max_speed;
  if (diverged) {
    up->reset = true;
    have_latest_cov_ = false;
    ++resets_;
    resetWindow(fallback);
    return false;
  }
  have_latest_cov_ = false;
  for (int k = 0; k < p.numKeyframes(); ++k) window_[k].x = p.state(k);
  for (const auto& kv : p.landmarks())
    if (kv.second.has_point && kv.second.status == LandmarkStatus::kActive) points_[kv.first] = kv.second.point;
  return true;
}

int FixedLagSmoother::releaseStationary(double t) {
  int released = 0;
  for (const auto& e : window_) released += e.t >= t ? static_cast<int>(stationary_.erase(e.id)) : 0;
  if (released > 0) {
    FixedLagUpdate up;
    solveWindow(window_.back().x, &up);
  }
  return released;
}

// Schur complement of the oldest keyframe in the factors that touch it (docs/backend.md,
// "Marginalization").
void FixedLagSmoother::marginalizeOldest() {
  const int id0 = window_.front().id;
  Problem p = buildProblem(true);
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  linearizeDense(p, &H, &g);
  std::vector<int> rest;  // window positions coupled to the oldest keyframe
  for (int k = 1; k < p.numKeyframes(); ++k)
    if (H.block<15, 15>(15 * k, 15 * k).cwiseAbs().maxCoeff() > 0.0) rest.push_back(k);
  const int m = 15 * static_cast<int>(rest.size());
  Eigen::MatrixXd Hrr(m, m), Hr0(m, 15);
  Eigen::VectorXd gr(m);
  for (std::size_t a = 0; a < rest.size(); ++a) {
    Hr0.middleRows<15>(15 * a) = H.block<15, 15>(15 * rest[a], 0);
    gr.segment<15>(15 * a) = g.segment<15>(15 * rest[a]);
    for (std::size_t b = 0; b < rest.size(); ++b)
      Hrr.block<15, 15>(15 * a, 15 * b) = H.block<15, 15>(15 * rest[a], 15 * rest[b]);
  }
  const Eigen::LDLT<Mat15> H00(H.topLeftCorner<15, 15>());
  Hrr -= Hr0 * H00.solve(Hr0.transpose());
  gr -= Hr0 * H00.solve(g.head<15>());
  LinearPrior np;
  for (int k : rest) {
    np.keys.push_back(window_[k].id);
    np.linearization.push_back(window_[k].x);
  }
  np.H = 0.5 * (Hrr + Hrr.transpose());
  np.b = gr;
  projectPositiveSemidefinite(&np);
  setPrior(std::move(np));

  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto& obs = it->second;
    const bool seen_by_oldest = obs.front().keyframe_id == id0;
    const auto lm = p.landmarks().find(it->first);
    const bool in_prior = seen_by_oldest && lm != p.landmarks().end() && lm->second.status == LandmarkStatus::kActive;
    if (in_prior && opt_.marginalize_landmarks) {
      points_.erase(it->first);
      it = tracks_.erase(it);
      continue;
    }
    if (seen_by_oldest) obs.erase(obs.begin());
    if (obs.empty()) {
      points_.erase(it->first);
      it = tracks_.erase(it);
    } else {
      ++it;
    }
  }
  stationary_.erase(id0);
  have_latest_cov_ = false;
  done_.push_back(window_.front());
  window_.pop_front();
  edges_.pop_front();
}

void FixedLagSmoother::resetWindow(const KeyframeState& x) {
  KeyframeEstimate last = window_.back();
  last.x = x;
  for (std::size_t k = 0; k + 1 < window_.size(); ++k) done_.push_back(window_[k]);
  window_ = {last};
  grown_ = false;
  edges_.clear();
  tracks_.clear();
  points_.clear();
  stationary_.clear();
  Vec15 s;
  s << Vec3::Constant(opt_.reset_sigma_rot), Vec3::Constant(opt_.reset_sigma_pos), Vec3::Constant(opt_.reset_sigma_vel),
      Vec3::Constant(opt_.reset_sigma_acc_bias), Vec3::Constant(opt_.reset_sigma_gyro_bias);
  setPrior(LinearPrior{{last.id}, {x}, Eigen::MatrixXd(s.cwiseAbs2().cwiseInverse().asDiagonal()), Eigen::VectorXd::Zero(15)});
}

std::vector<KeyframeEstimate> FixedLagSmoother::history() const {
  std::vector<KeyframeEstimate> h = done_;
  h.insert(h.end(), window_.begin(), window_.end());
  return h;
}

Mat15 FixedLagSmoother::latestCovariance() {
  if (window_.empty()) throw std::logic_error("FixedLagSmoother::latestCovariance before initialize()");
  if (!have_latest_cov_) {
    Problem p = buildProblem(false);
    latest_cov_ = marginalCovariance(p, {p.numKeyframes() - 1});
    have_latest_cov_ = true;
  }
  return latest_cov_;
}

FrameRefinement FixedLagSmoother::refineFrame(const PreintegratedImu& pim, const std::vector<std::pair<int, Vec2>>& obs,
                                              const std::vector<Mat2>& whitening) {
  if (window_.empty()) throw std::logic_error("FixedLagSmoother::refineFrame before initialize()");
  if (!(pim.deltaT() > 0.0)) throw std::invalid_argument("FixedLagSmoother::refineFrame: empty preintegration");
  checkObservations(obs, whitening);
  // Each observed point's information from its window observations at the window's estimates.
  std::map<int, Mat3> point_info;
  const int id0 = window_.front().id;
  for (const auto& o : obs) {
    const auto pt = points_.find(o.first);
    const auto tr = tracks_.find(o.first);
    if (pt == points_.end() || tr == tracks_.end()) continue;
    Mat3& H = point_info[o.first];
    H.setZero();
    for (const TrackObservation& v : tr->second)
      H += pointInformation(vision_, window_[v.keyframe_id - id0].x.nav, v.uv, v.W, pt->second);
  }
  return refineAfterKeyframe(vision_, window_.back().x, latestCovariance(), pim, obs, whitening, points_, point_info);
}

}  // namespace previo
