#include "previo/graph/incremental_smoother.h"

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "previo/graph/keyframe_observations.h"
#include "previo/graph/prior_factor.h"
#include "previo/imu/bias_factor.h"
#include "previo/imu/imu_factor.h"
#include "previo/vision/landmark_block.h"
#include "previo/vision/projection.h"

namespace previo {

namespace {
constexpr const char* kWho = "IncrementalSmoother";
// Views per point for its covariance in refineFrame (the most recent ones): a landmark seen over the
// whole run would otherwise cost in proportion to its age.
constexpr std::size_t kPointCovarianceViews = 30;
}  // namespace

IncrementalSmoother::IncrementalSmoother(const VisionOptions& vision, const IncrementalOptions& options)
    : vision_(vision), opt_(options) {
  if (!(options.relinearize_threshold >= 0.0))
    throw std::invalid_argument("IncrementalOptions.relinearize_threshold must be >= 0");
  if (!(options.reobserved_relinearize_threshold >= 0.0))
    throw std::invalid_argument("IncrementalOptions.reobserved_relinearize_threshold must be >= 0");
  if (!(options.wildfire_threshold >= 0.0)) throw std::invalid_argument("IncrementalOptions.wildfire_threshold must be >= 0");
  if (options.passes < 1) throw std::invalid_argument("IncrementalOptions.passes must be >= 1");
  if (options.cached_keyframes < 0) throw std::invalid_argument("IncrementalOptions.cached_keyframes must be >= 0");
  if (options.report_keyframes < 0) throw std::invalid_argument("IncrementalOptions.report_keyframes must be >= 0");
  if (!(options.zero_velocity_sigma > 0.0)) throw std::invalid_argument("IncrementalOptions.zero_velocity_sigma must be > 0");
  tree_.setCacheHorizon(options.cached_keyframes * options.passes);
}

KeyframeState IncrementalSmoother::estimate(int k) const {
  Vec15 d;
  d << tree_.step(pose_node_[k]), tree_.step(motion_node_[k]);
  return theta_[k].retract(d);
}

KeyframeEstimate IncrementalSmoother::estimateOf(int k) const {
  if (k < 0 || k >= numKeyframes()) throw std::logic_error("IncrementalSmoother: no keyframe (before initialize()?)");
  return {k, t_[k], estimate(k)};
}

std::vector<KeyframeEstimate> IncrementalSmoother::history() const {
  std::vector<KeyframeEstimate> h;
  h.reserve(theta_.size());
  for (int k = 0; k < numKeyframes(); ++k) h.push_back(estimateOf(k));
  return h;
}

void IncrementalSmoother::addKeyframeNodes(double t, const KeyframeState& x) {
  t_.push_back(t);
  theta_.push_back(x);
  pose_node_.push_back(tree_.addNode(6));
  motion_node_.push_back(tree_.addNode(9));
  kf_factors_of_.emplace_back();
  landmarks_of_.emplace_back();
}

// J^T J and J^T r over the keys' pose and motion nodes (the first 6 and last 9 tangent components),
// leaving out a node whose columns are zero (the bias random walk and a velocity prior touch no pose).
HessianFactor IncrementalSmoother::linearize(const KeyframeFactor& f) const {
  const std::vector<int>& keys = f.keys();
  const KeyframeState* xs[kFactorMaxKeys];
  for (std::size_t i = 0; i < keys.size(); ++i) xs[i] = &theta_[keys[i]];
  FactorResidual r;
  FactorJacobian J[kFactorMaxKeys];
  f.linearize(xs, &r, J);
  Eigen::MatrixXd A(r.size(), 15 * keys.size());
  HessianFactor h;
  int cols = 0;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (!J[i].leftCols<6>().isZero(0.0)) {
      A.middleCols<6>(cols) = J[i].leftCols<6>();
      cols += 6;
      h.nodes.push_back(pose_node_[keys[i]]);
    }
    if (!J[i].rightCols<9>().isZero(0.0)) {
      A.middleCols<9>(cols) = J[i].rightCols<9>();
      cols += 9;
      h.nodes.push_back(motion_node_[keys[i]]);
    }
  }
  const auto Au = A.leftCols(cols);
  h.H.noalias() = Au.transpose() * Au;
  h.g.noalias() = Au.transpose() * r;
  return h;
}

int IncrementalSmoother::addKfFactor(std::shared_ptr<KeyframeFactor> f) {
  const int idx = static_cast<int>(kf_factors_.size());
  kf_factors_.push_back({f, tree_.addFactor(linearize(*f))});
  for (int k : f->keys()) kf_factors_of_[k].push_back(idx);
  return idx;
}

bool IncrementalSmoother::observationFactor(const Track& tr, std::size_t a, HessianFactor* f) const {
  const Observation& o = tr.l.obs[a];
  if (!(pointInCamera(theta_[o.keyframe].nav, vision_.camera, tr.theta).z() > vision_.triangulation.min_depth))
    return false;
  Landmark one;
  one.obs = {o};
  one.point = tr.theta;
  one.has_point = true;
  one.status = LandmarkStatus::kActive;
  Mat6 Hpp;
  Vec6 gp;
  Mat63 Hpl;
  LandmarkBlocks b{&Hpp, &gp, &Hpl};
  if (!std::isfinite(LandmarkBlock::of(vision_, one).linearize(vision_, theta_, one, &b))) return false;
  f->nodes = {pose_node_[o.keyframe], tr.point};
  f->H.resize(9, 9);
  f->H << Hpp, Hpl, Hpl.transpose(), b.H_ll;
  f->g.resize(9);
  f->g << gp, b.g_l;
  return true;
}

void IncrementalSmoother::relinearizeLandmark(int id, Track& tr, const std::set<int>* keyframes) {
  const LandmarkBlock& model = LandmarkBlock::of(vision_, tr.l);
  if (model.isVariable()) {
    if (tr.point < 0) {  // not yet a variable: it joins when its views triangulate it
      if (!model.activate(vision_, theta_, &tr.l)) return;
      tr.point = tree_.addNode(3);
      tr.theta = tr.l.point;
      point_track_[tr.point] = id;
      keyframes = nullptr;
    } else {
      // The batch solver's activity rule at the linearization points (views in front, parallax): a point
      // that fails it leaves the graph, held at its linearization point by a unit prior until it passes.
      tr.l.point = tr.theta;
      if (!model.activate(vision_, theta_, &tr.l)) {
        for (int& h : tr.obs_factors)
          if (h >= 0) tree_.removeFactor(h), h = -1;
        if (tr.hold < 0) tr.hold = tree_.addFactor({{tr.point}, Eigen::MatrixXd::Identity(3, 3), Eigen::VectorXd::Zero(3)});
        return;
      }
      if (tr.hold >= 0) {
        tree_.removeFactor(tr.hold);
        tr.hold = -1;
        keyframes = nullptr;
      }
    }
    tr.obs_factors.resize(tr.l.obs.size(), -1);
    for (std::size_t a = 0; a < tr.l.obs.size(); ++a) {
      int& h = tr.obs_factors[a];
      if (h >= 0 && keyframes && !keyframes->count(tr.l.obs[a].keyframe)) continue;
      HessianFactor f;
      if (observationFactor(tr, a, &f)) {
        if (h >= 0)
          tree_.replaceFactor(h, std::move(f));
        else
          h = tree_.addFactor(std::move(f));
      } else if (h >= 0) {
        tree_.removeFactor(h);
        h = -1;
      }
    }
    return;
  }
  // Structureless: re-triangulated at the linearization points, the point eliminated by the Schur
  // complement of its views (Forster eqs. (45)-(46)).
  const std::size_t n = tr.l.obs.size();
  std::vector<Mat6> Hpp(n);
  std::vector<Vec6> gp(n);
  std::vector<Mat63> Hpl(n);
  LandmarkBlocks b{Hpp.data(), gp.data(), Hpl.data()};
  bool ok = model.activate(vision_, theta_, &tr.l) && std::isfinite(model.linearize(vision_, theta_, tr.l, &b));
  const Eigen::LLT<Mat3> llt(b.H_ll);  // fails unless H_ll is positive definite
  ok = ok && llt.info() == Eigen::Success;
  if (!ok) {
    if (tr.factor >= 0) tree_.removeFactor(tr.factor);
    tr.factor = -1;
    return;
  }
  // In low-rank form (graph/bayes_tree.h): H_ac = [a == c] Hpp_a - W_a W_c^T with W_a = Hpl_a L^-T,
  // Hll = L L^T, so that W_a W_c^T = Hpl_a Hll^-1 Hpl_c^T.
  HessianFactor f;
  f.D.resize(n);
  f.W.resize(6 * n, 3);
  f.g.resize(6 * n);
  const Vec3 wl = llt.solve(b.g_l);
  for (std::size_t a = 0; a < n; ++a) {
    f.nodes.push_back(pose_node_[tr.l.obs[a].keyframe]);
    f.D[a] = Hpp[a];
    f.W.middleRows<6>(6 * a) = llt.matrixL().solve(Hpl[a].transpose()).transpose();
    f.g.segment<6>(6 * a) = gp[a] - Hpl[a] * wl;
  }
  if (tr.factor >= 0)
    tree_.replaceFactor(tr.factor, std::move(f));
  else
    tr.factor = tree_.addFactor(std::move(f));
}

void IncrementalSmoother::addObservations(int k, const std::vector<std::pair<int, Vec2>>& obs,
                                          const std::vector<Mat2>& whitening) {
  const std::set<int> here{k};
  for (std::size_t i = 0; i < obs.size(); ++i) {
    Track& tr = tracks_[obs[i].first];
    Observation o;
    o.keyframe = k;
    o.uv = obs[i].second;
    if (!whitening.empty()) o.W = whitening[i];
    tr.l.obs.push_back(o);
    landmarks_of_[k].push_back(obs[i].first);
    relinearizeLandmark(obs[i].first, tr, &here);
  }
}

int IncrementalSmoother::relinearize(double tol, bool whole_run, const std::vector<std::pair<int, Vec2>>* seen_now) {
  std::set<int> kfs, pts;
  // Within the cached keyframes only, unless asked for the whole run: relinearizing an older variable
  // would re-eliminate its clique's subtree, whose cached information was dropped (a spike in proportion
  // to the run's length); its estimate still moves by its step.
  const int k0 = whole_run || opt_.cached_keyframes == 0 ? 0 : std::max(0, numKeyframes() - opt_.cached_keyframes);
  for (int k = k0; k < numKeyframes(); ++k) {
    Vec15 d;
    d << tree_.step(pose_node_[k]), tree_.step(motion_node_[k]);
    if (d.cwiseAbs().maxCoeff() > tol) {
      theta_[k] = theta_[k].retract(d);
      tree_.clearStep(pose_node_[k]);
      tree_.clearStep(motion_node_[k]);
      kfs.insert(k);
    }
  }
  auto relinearizePoint = [&](int id, Track& tr, double threshold) {
    const Eigen::VectorXd& s = tree_.step(tr.point);
    if (s.cwiseAbs().maxCoeff() > threshold) {
      tr.theta += s;
      tree_.clearStep(tr.point);
      pts.insert(id);
    }
  };
  const int first_node = k0 > 0 ? pose_node_[k0] : 0;
  for (auto it = point_track_.lower_bound(first_node); it != point_track_.end(); ++it)
    relinearizePoint(it->second, tracks_[it->second], tol);
  // An older point that the new keyframe sees again: its clique is in this update's top anyway, but its
  // old views' cliques join it (docs/incremental_smoothing.md, "Relinearization").
  if (seen_now)
    for (const auto& o : *seen_now) {
      auto f = tracks_.find(o.first);
      if (f != tracks_.end() && f->second.point >= 0 && f->second.point < first_node)
        relinearizePoint(f->first, f->second, std::max(tol, opt_.reobserved_relinearize_threshold));
    }
  std::set<int> factors, landmarks(pts.begin(), pts.end());
  for (int k : kfs) {
    factors.insert(kf_factors_of_[k].begin(), kf_factors_of_[k].end());
    landmarks.insert(landmarks_of_[k].begin(), landmarks_of_[k].end());
  }
  for (int i : factors)
    if (kf_factors_[i].handle >= 0) tree_.replaceFactor(kf_factors_[i].handle, linearize(*kf_factors_[i].f));
  for (int id : landmarks) relinearizeLandmark(id, tracks_[id], pts.count(id) ? nullptr : &kfs);
  return static_cast<int>(kfs.size() + pts.size());
}

void IncrementalSmoother::eliminateAndSolve(double wildfire, IncrementalUpdate* up) {
  std::vector<int> seen;  // the points of the latest keyframe: the next keyframes see them again
  for (int id : landmarks_of_.back()) {
    const Track& tr = tracks_.at(id);
    if (tr.point >= 0) seen.push_back(tr.point);
  }
  const EliminationStats s = tree_.eliminate({pose_node_.back(), motion_node_.back()}, seen);
  up->elimination.cliques += s.cliques;
  up->elimination.nodes += s.nodes;
  up->elimination.factors += s.factors;
  up->elimination.max_dim = std::max(up->elimination.max_dim, s.max_dim);
  up->elimination.regularized += s.regularized;
  up->solved += tree_.solve(wildfire);
  ++up->passes;
}

// A landmark's point at the current estimates: a projection point is its linearization point plus its
// step; a structureless one is refined from its triangulated point at the estimates of its views (its
// linearization point lags them by up to the relinearization threshold). False if the landmark takes no
// part or its refinement fails.
bool IncrementalSmoother::pointAtEstimates(const Track& tr, Vec3* p) const {
  if (tr.point >= 0 && tr.hold < 0) {
    *p = tr.theta + tree_.step(tr.point);
    return true;
  }
  if (tr.factor < 0) return false;
  std::vector<NavState> navs;
  std::vector<const NavState*> poses;
  std::vector<Vec2> uv;
  std::vector<Mat2> W;
  navs.reserve(tr.l.obs.size());
  for (const Observation& o : tr.l.obs) {
    navs.push_back(estimate(o.keyframe).nav);
    uv.push_back(o.uv);
    W.push_back(o.W);
  }
  for (const NavState& n : navs) poses.push_back(&n);
  *p = tr.l.point;
  const TriangulationOptions& t = vision_.triangulation;
  return refinePoint(poses, uv, vision_.camera, t.min_depth, t.gauss_newton_iterations, p, vision_.loss, vision_.sigma, &W);
}

const std::map<int, Vec3>& IncrementalSmoother::points() const {
  if (points_valid_) return points_;
  points_valid_ = true;
  points_.clear();
  Vec3 p;
  for (int id : landmarks_of_.back())
    if (pointAtEstimates(tracks_.at(id), &p)) points_[id] = p;
  return points_;
}

void IncrementalSmoother::initialize(double t, const KeyframeState& x0, const Mat15& cov,
                                     const std::vector<std::pair<int, Vec2>>& obs, const std::vector<Mat2>& whitening) {
  const Eigen::LLT<Mat15> llt(cov);
  if (llt.info() != Eigen::Success || !cov.allFinite())
    throw std::invalid_argument("IncrementalSmoother::initialize: prior covariance is not positive definite");
  if (!(x0.nav.R.allFinite() && x0.nav.p.allFinite() && x0.nav.v.allFinite() && x0.ba.allFinite() && x0.bg.allFinite()))
    throw std::invalid_argument("IncrementalSmoother::initialize: non-finite state");
  checkKeyframeObservations(kWho, obs, whitening);
  *this = IncrementalSmoother(vision_, opt_);
  addKeyframeNodes(t, x0);
  addKfFactor(std::make_shared<PriorFactor>(PriorFactor::fromCovariance(0, x0, cov)));
  addObservations(0, obs, whitening);
  IncrementalUpdate up;
  eliminateAndSolve(opt_.wildfire_threshold, &up);
  points_valid_ = false;
  causal_.push_back(latest());
}

IncrementalUpdate IncrementalSmoother::addKeyframe(double t, const PreintegratedImu& pim,
                                                   const std::vector<std::pair<int, Vec2>>& obs,
                                                   const std::vector<Mat2>& whitening, bool stationary) {
  if (theta_.empty()) throw std::logic_error("IncrementalSmoother::addKeyframe before initialize()");
  if (!(t > t_.back()))
    throw std::invalid_argument("IncrementalSmoother::addKeyframe: time " + std::to_string(t) +
                                " is not after the previous keyframe's " + std::to_string(t_.back()));
  if (!(pim.deltaT() > 0.0)) throw std::invalid_argument("IncrementalSmoother::addKeyframe: empty preintegration");
  checkKeyframeObservations(kWho, obs, whitening);
  const auto t0 = std::chrono::steady_clock::now();
  IncrementalUpdate up;
  up.relinearized += relinearize(opt_.relinearize_threshold, false, &obs);
  const KeyframeState prev = estimate(numKeyframes() - 1);
  const KeyframeState predicted(pim.predict(prev.nav, prev.ba, prev.bg), prev.ba, prev.bg);
  if (!(predicted.nav.p.allFinite() && predicted.nav.v.allFinite() && predicted.nav.R.allFinite()))
    throw std::invalid_argument("IncrementalSmoother::addKeyframe: the IMU prediction is not finite");
  const int k = numKeyframes();
  addKeyframeNodes(t, predicted);
  addKfFactor(std::make_shared<ImuFactor>(k - 1, k, pim));
  addKfFactor(std::make_shared<BiasRandomWalkFactor>(k - 1, k, pim.deltaT(), pim.params()));
  if (stationary) {
    const KeyframeState at_rest;  // v = 0 (only the velocity rows of the factor are used)
    zero_velocity_[k] = addKfFactor(std::make_shared<PriorFactor>(PriorFactor::velocity(k, at_rest, opt_.zero_velocity_sigma)));
  }
  addObservations(k, obs, whitening);
  eliminateAndSolve(opt_.wildfire_threshold, &up);
  while (up.passes < opt_.passes) {
    const int moved = relinearize(opt_.relinearize_threshold, false);
    if (moved == 0) break;
    up.relinearized += moved;
    eliminateAndSolve(opt_.wildfire_threshold, &up);
  }
  points_valid_ = false;
  causal_.push_back(latest());
  up.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  up.report.status = SolveStatus::kConverged;
  up.report.iterations = up.report.linearizations = up.passes;
  if (opt_.report_keyframes > 0) up.report.final_cost = recentCost(opt_.report_keyframes);
  up.report.time_s = up.time_s;
  return up;
}

double IncrementalSmoother::recentCost(int keyframes) const {
  const int k0 = std::max(0, numKeyframes() - keyframes);
  std::map<int, KeyframeState> x;
  for (int k = k0; k < numKeyframes(); ++k) x[k] = estimate(k);
  double c = 0.0;
  std::set<int> done;
  for (int k = k0; k < numKeyframes(); ++k) {
    for (int i : kf_factors_of_[k]) {
      const KfFactor& f = kf_factors_[i];
      if (f.handle < 0 || !done.insert(i).second) continue;
      const KeyframeState* xs[kFactorMaxKeys];
      bool inside = true;
      for (std::size_t a = 0; a < f.f->keys().size(); ++a) {
        inside = inside && f.f->keys()[a] >= k0;
        if (inside) xs[a] = &x[f.f->keys()[a]];
      }
      if (inside) c += 0.5 * f.f->residual(xs).squaredNorm();
    }
    for (int id : landmarks_of_[k]) {
      const auto pt = points().find(id);
      Vec3 p;
      if (pt != points().end())
        p = pt->second;
      else if (!pointAtEstimates(tracks_.at(id), &p))
        continue;
      const Track& tr = tracks_.at(id);
      for (const Observation& o : tr.l.obs) {
        if (o.keyframe != k) continue;
        Projection pr;
        if (!project(x[k].nav, vision_.camera, p, o.uv, vision_.triangulation.min_depth, &pr, ProjectionJacobians::kNone))
          continue;
        c += 0.5 * vision_.loss.rho(((1.0 / vision_.sigma) * o.W * pr.r).squaredNorm());
      }
    }
  }
  return c;
}

int IncrementalSmoother::releaseStationary(double t) {
  int released = 0;
  for (auto it = zero_velocity_.begin(); it != zero_velocity_.end();) {
    if (t_[it->first] >= t) {
      KfFactor& f = kf_factors_[it->second];
      tree_.removeFactor(f.handle);
      f.handle = -1;
      it = zero_velocity_.erase(it);
      ++released;
    } else {
      ++it;
    }
  }
  if (released > 0) {
    IncrementalUpdate up;
    eliminateAndSolve(opt_.wildfire_threshold, &up);
    points_valid_ = false;
  }
  return released;
}

int IncrementalSmoother::converge(int max_passes, double tol) {
  if (theta_.empty()) throw std::logic_error("IncrementalSmoother::converge before initialize()");
  int passes = 0;
  IncrementalUpdate up;
  while (passes < max_passes && relinearize(tol, true) > 0) {
    eliminateAndSolve(0.0, &up);
    ++passes;
  }
  points_valid_ = false;
  return passes;
}

Mat15 IncrementalSmoother::latestCovariance() const {
  if (theta_.empty()) throw std::logic_error("IncrementalSmoother::latestCovariance before initialize()");
  return tree_.rootMarginal({pose_node_.back(), motion_node_.back()});
}

FrameRefinement IncrementalSmoother::refineFrame(const PreintegratedImu& pim, const std::vector<std::pair<int, Vec2>>& obs,
                                                 const std::vector<Mat2>& whitening) {
  if (theta_.empty()) throw std::logic_error("IncrementalSmoother::refineFrame before initialize()");
  if (!(pim.deltaT() > 0.0)) throw std::invalid_argument("IncrementalSmoother::refineFrame: empty preintegration");
  checkKeyframeObservations(kWho, obs, whitening);
  std::map<int, Mat3> point_info;
  for (const auto& o : obs) {
    const auto pt = points().find(o.first);
    if (pt == points().end()) continue;
    const std::vector<Observation>& views = tracks_.at(o.first).l.obs;
    Mat3& H = point_info[o.first];
    H.setZero();
    for (std::size_t a = views.size() > kPointCovarianceViews ? views.size() - kPointCovarianceViews : 0; a < views.size(); ++a)
      H += pointInformation(vision_, estimate(views[a].keyframe).nav, views[a].uv, views[a].W, pt->second);
  }
  return refineAfterKeyframe(vision_, latest().x, latestCovariance(), pim, obs, whitening, points(), point_info);
}

Problem IncrementalSmoother::problem() const {
  Problem p(vision_);
  for (int k = 0; k < numKeyframes(); ++k) p.addKeyframe(estimate(k));
  for (const KfFactor& f : kf_factors_)
    if (f.handle >= 0) p.addFactor(f.f);
  for (const auto& kv : tracks_) {
    const bool part = kv.second.factor >= 0 || (kv.second.point >= 0 && kv.second.hold < 0);
    if (!part) continue;  // not (or no longer) part of the graph
    for (const Observation& o : kv.second.l.obs) {
      if (o.hasDepth())
        p.addObservation(kv.first, o.keyframe, o.uv, o.depth);
      else
        p.addObservation(kv.first, o.keyframe, o.uv, o.W);
    }
    if (kv.second.point >= 0) p.setLandmarkPoint(kv.first, kv.second.theta + tree_.step(kv.second.point));
  }
  return p;
}

}  // namespace previo
