#include "previo/graph/levenberg_marquardt.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "previo/graph/block_system.h"

namespace previo {

const char* toString(SolveStatus s) {
  switch (s) {
    case SolveStatus::kConverged: return "converged";
    case SolveStatus::kMaxIterations: return "max iterations";
    case SolveStatus::kNoDecrease: return "no decrease (lambda at its maximum)";
    case SolveStatus::kFailed: return "failed";
  }
  return "?";
}

namespace {

using Mat63 = Eigen::Matrix<double, 6, 3>;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Blocks of the keyframe factors and the prior (full), and of the landmarks (pose-only), except for the
// landmarks that stay point variables (`kept`), whose observing keyframes go to *points instead.
std::vector<std::pair<int, int>> patternPairs(const Problem& p, std::vector<Landmark*>* lms,
                                              std::vector<std::pair<int, int>>* pose_pairs,
                                              const std::vector<char>& kept, std::vector<std::vector<int>>* points) {
  std::vector<std::pair<int, int>> pairs;
  for (const auto& f : p.factors())
    for (int a : f->keys())
      for (int b : f->keys()) pairs.emplace_back(a, b);
  if (const LinearPrior* pr = p.linearPrior())
    for (int a : pr->keys)
      for (int b : pr->keys) pairs.emplace_back(a, b);
  for (auto& kv : const_cast<Problem&>(p).mutableLandmarks()) {
    const auto& obs = kv.second.obs;
    if (kept[lms->size()]) {
      points->emplace_back();
      for (const Observation& o : obs) points->back().push_back(o.keyframe);
    } else {
      for (std::size_t a = 0; a < obs.size(); ++a)
        for (std::size_t b = a + 1; b < obs.size(); ++b) pose_pairs->emplace_back(obs[a].keyframe, obs[b].keyframe);
    }
    lms->push_back(&kv.second);
  }
  return pairs;
}

// Which landmarks stay point variables of the factorization: those seen more than schur_max_views
// times, on the sparse path, when the caller steps (keep_points).
std::vector<char> keptLandmarks(const Problem& p, const SolverOptions& o, bool keep_points) {
  std::vector<char> kept;
  const bool sparse = !BlockSystem::isDense(p.numKeyframes(), o.dense_max_dim);
  for (const auto& kv : p.landmarks())
    kept.push_back(keep_points && sparse && static_cast<int>(kv.second.obs.size()) > o.schur_max_views);
  return kept;
}

BlockSystem makeSystem(const Problem& p, const SolverOptions& o, const std::vector<char>& kept,
                       std::vector<Landmark*>* lms) {
  std::vector<std::pair<int, int>> pose_pairs;
  std::vector<std::vector<int>> points;
  const std::vector<std::pair<int, int>> pairs = patternPairs(p, lms, &pose_pairs, kept, &points);
  return BlockSystem(p.numKeyframes(), pairs, o.dense_max_dim, pose_pairs, points);
}

// Linearization of a problem and the damped reduced keyframe systems built from it. keep_points (for
// stepping only): long-track landmarks stay point variables of the factorization (keptLandmarks).
class Linearizer {
 public:
  Linearizer(Problem& p, const SolverOptions& o, bool keep_points = false)
      : p_(p), o_(o), kept_(keptLandmarks(p, o, keep_points)), sys_(makeSystem(p, o, kept_, &lms_)) {
    const int n = p.numKeyframes();
    g_.resize(15 * n);
    lm_.resize(lms_.size());
    std::size_t nobs = 0, npairs = 0;
    int npoints = 0;
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const std::size_t m = lms_[li]->obs.size();
      lm_[li].obs0 = nobs;
      lm_[li].pair0 = npairs;
      if (kept_[li]) lm_[li].point = npoints++;
      nobs += m;
      npairs += kept_[li] ? m : m * (m + 1) / 2;  // a point variable needs only its diagonal pose blocks
    }
    points_.resize(npoints);
    Hkl_.resize(nobs);
    pair_idx_.resize(npairs);
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const auto& obs = lms_[li]->obs;
      std::size_t q = lm_[li].pair0;
      for (std::size_t a = 0; a < obs.size(); ++a)
        for (std::size_t b = a; b < (kept_[li] ? a + 1 : obs.size()); ++b)
          pair_idx_[q++] = sys_.index(obs[a].keyframe, obs[b].keyframe);
    }
  }

  // Linearizes at the problem's current values; returns the cost there.
  double linearize() {
    sys_.setZero();
    g_.setZero();
    double cost = 0.0;
    FactorResidual r;
    FactorJacobian J[8];
    const KeyframeState* xs[8];
    const auto& states = p_.states();
    for (const auto& f : p_.factors()) {
      const auto& keys = f->keys();
      for (std::size_t k = 0; k < keys.size(); ++k) xs[k] = &states[keys[k]];
      f->linearize(xs, &r, J);
      cost += 0.5 * r.squaredNorm();
      for (std::size_t a = 0; a < keys.size(); ++a) {
        g_.segment<15>(15 * keys[a]).noalias() += J[a].transpose() * r;
        for (std::size_t b = a; b < keys.size(); ++b) {
          const Mat15 M = J[a].transpose().lazyProduct(J[b]);  // small: no GEMM packing
          sys_.add(keys[a], keys[b], M);
          if (a != b && keys[a] == keys[b]) sys_.add(keys[a], keys[b], M.transpose());
        }
      }
    }
    if (const LinearPrior* pr = p_.linearPrior()) {
      Eigen::MatrixXd Hp;
      Eigen::VectorXd gp;
      cost += linearizePrior(*pr, states, &Hp, &gp);
      const auto& keys = pr->keys;
      for (std::size_t a = 0; a < keys.size(); ++a) {
        g_.segment<15>(15 * keys[a]) += gp.segment<15>(15 * a);
        for (std::size_t b = a; b < keys.size(); ++b) {
          const Mat15 M = Hp.block<15, 15>(15 * a, 15 * b);
          sys_.add(keys[a], keys[b], M);
          if (a != b && keys[a] == keys[b]) sys_.add(keys[a], keys[b], M.transpose());
        }
      }
    }
    const VisionOptions& vo = p_.vision();
    const double w = 1.0 / vo.sigma;
    Projection pr;
    RgbdProjection rd;
    active_ = 0;
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      Landmark& l = *lms_[li];
      LmLin& d = lm_[li];
      d.active = activate(&l);
      if (!d.active && d.point >= 0)  // an inactive point variable must not couple to its poses
        std::fill(Hkl_.begin() + d.obs0, Hkl_.begin() + d.obs0 + l.obs.size(), Mat63::Zero());
      if (!d.active) continue;
      ++active_;
      d.Hll.setZero();
      d.gl.setZero();
      for (std::size_t a = 0; a < l.obs.size(); ++a) {
        const Observation& o = l.obs[a];
        if (o.hasDepth()) {  // Liu eqs. (3)-(9): the depth row joins the landmark's rows, so the Schur step has it
          projectRgbd(states[o.keyframe].nav, vo.camera, l.point, Vec3(o.uv.x(), o.uv.y(), o.depth), -kInf, &rd);
          Mat3 Wd = Mat3::Zero();  // whitening of the (u, v, d) residual
          Wd.topLeftCorner<2, 2>() = w * o.W;
          Wd(2, 2) = 1.0 / vo.depth_sigma;
          const Mat36 Jp = Wd * rd.J_pose;
          const Mat3 Jl = Wd * rd.J_point;
          cost += addObservationRows<3>(l, d, a, Wd * rd.r, Jp, Jl);
        } else {
          project(states[o.keyframe].nav, vo.camera, l.point, o.uv, -kInf, &pr);
          const Mat2 Wo = w * o.W;
          const Mat26 Jp = Wo * pr.J_pose;
          const Mat23 Jl = Wo * pr.J_point;
          cost += addObservationRows<2>(l, d, a, Wo * pr.r, Jp, Jl);
        }
      }
    }
    D_ = o_.diagonal_damping ? Eigen::VectorXd(sys_.diagonal().cwiseMax(o_.min_diagonal))
                             : Eigen::VectorXd::Ones(sys_.dim());
    if (p_.vision().model == VisionModel::kStructureless) schurIntoBlocks(0.0);
    return cost;
  }

  // Solves the damped reduced system; writes the keyframe step, the landmark steps (kLandmark) and
  // the decrease predicted by the quadratic model. False if the system is not positive definite.
  bool step(double lambda, Eigen::VectorXd* dx, std::vector<Vec3>* dl, double* predicted) {
    const bool structureless = p_.vision().model == VisionModel::kStructureless;
    // Structureless: the blocks already hold the lambda-free reduced system (damping is added in the
    // factorization), and schur_ is empty.
    if (!structureless) {
      schur_.assign(sys_.numBlocks(), Mat6::Zero());
      schur(lambda, &g_reduced_, [this](int idx) -> Mat6& { return schur_[idx]; });
    }
    // Point variables: undamped for structureless landmarks, whose point is re-triangulated, not stepped.
    // An inactive one enters as an identity block without couplings, so its step is zero.
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const LmLin& d = lm_[li];
      if (d.point < 0) continue;
      points_[d.point] = d.active ? BlockSystem::Point{structureless ? d.Hll : dampedHll(d, lambda), -d.gl, &Hkl_[d.obs0]}
                                  : BlockSystem::Point{Mat3::Identity(), Vec3::Zero(), &Hkl_[d.obs0]};
    }
    const Eigen::VectorXd damping = lambda * D_;
    if (!sys_.solve(damping, -g_reduced_, dx, schur_, points_, &dpoints_)) return false;
    // Decrease of the damped quadratic model, 1/2 h^T (lambda D h - g) over h = (dx, dl) and the full
    // gradient g = (g_x, g_l): landmarks' terms are added below; structureless landmarks are eliminated
    // exactly, so there it is the reduced gradient's (point variables' terms added below).
    *predicted = 0.5 * dx->dot(damping.cwiseProduct(*dx) - (structureless ? g_reduced_ : g_));
    dl->assign(lms_.size(), Vec3::Zero());
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const LmLin& d = lm_[li];
      if (!d.active || (structureless && d.point < 0)) continue;
      auto Hlx_dx = [&] {  // H_lx dx
        Vec3 v = Vec3::Zero();
        for (std::size_t a = 0; a < lms_[li]->obs.size(); ++a)
          v.noalias() += Hkl_[d.obs0 + a].transpose() * dx->segment<6>(15 * lms_[li]->obs[a].keyframe);
        return v;
      };
      if (structureless) {  // g_reduced = g_x - H_xl H_ll^-1 g_l
        *predicted += 0.5 * Hlx_dx().dot(d.Hll.ldlt().solve(d.gl));
        continue;
      }
      (*dl)[li] = d.point >= 0 ? dpoints_[d.point] : Vec3(-dampedHll(d, lambda).ldlt().solve(d.gl + Hlx_dx()));
      const Vec3 Dl = lambda * landmarkDamping(d);
      *predicted += 0.5 * (*dl)[li].dot(Dl.cwiseProduct((*dl)[li]) - d.gl);
    }
    return dx->allFinite();
  }

  // Cost at x [+] dx with the landmark steps (kLandmark) or re-triangulated landmarks
  // (kStructureless), over the active set of the last linearization. Writes the new points.
  double candidate(const std::vector<KeyframeState>& xs, const std::vector<Vec3>& dl, std::vector<Vec3>* pts) {
    Problem& p = p_;
    std::vector<KeyframeState> saved = p.states();
    p.mutableStates() = xs;
    double cost = p.keyframeFactorCost() + p.priorCost();
    const VisionOptions& vo = p.vision();
    pts->resize(lms_.size());
    std::vector<const NavState*> poses;
    std::vector<Vec2> uv;
    std::vector<Mat2> W;
    for (std::size_t li = 0; li < lms_.size() && std::isfinite(cost); ++li) {
      Landmark& l = *lms_[li];
      if (!lm_[li].active) continue;
      Vec3 pt = l.point + dl[li];
      if (vo.model == VisionModel::kStructureless) {
        poses.clear();
        uv.clear();
        W.clear();
        for (const Observation& o : l.obs) {
          poses.push_back(&xs[o.keyframe].nav);
          uv.push_back(o.uv);
          W.push_back(o.W);
        }
        if (!refinePoint(poses, uv, vo.camera, vo.triangulation.min_depth, 3, &pt, vo.loss, vo.sigma, &W)) {
          cost = kInf;
          break;
        }
      }
      (*pts)[li] = pt;
      const Vec3 old = l.point;
      l.point = pt;
      cost += p.visionCost(l);
      l.point = old;
    }
    p.mutableStates() = std::move(saved);
    return cost;
  }

  void accept(const std::vector<KeyframeState>& xs, const std::vector<Vec3>& pts) {
    p_.mutableStates() = xs;
    for (std::size_t li = 0; li < lms_.size(); ++li)
      if (lm_[li].active) lms_[li]->point = pts[li];
  }

  // Reduced system without damping (for marginalization and covariances): the Schur complement is
  // added to the blocks, so no step may follow.
  BlockSystem& reduced(Eigen::VectorXd* g) {
    if (!points_.empty()) throw std::logic_error("Linearizer::reduced: the system has point variables");
    if (p_.vision().model != VisionModel::kStructureless) schurIntoBlocks(0.0);
    *g = g_reduced_;
    return sys_;
  }

  int active() const { return active_; }
  int inactive() const { return static_cast<int>(lms_.size()) - active_; }

 private:
  struct LmLin {
    std::size_t obs0 = 0, pair0 = 0;
    int point = -1;  // index of its point variable, or -1 (eliminated first)
    bool active = false;
    Mat3 Hll;
    Vec3 gl;
  };

  // Adds one observation's whitened rows (r, J_pose, J_point) under the robust loss to the keyframe
  // blocks, the landmark's blocks and the coupling Hkl; returns its cost 1/2 rho(|r|^2).
  template <int Rows>
  double addObservationRows(const Landmark& l, LmLin& d, std::size_t a, const Eigen::Matrix<double, Rows, 1>& r,
                            const Eigen::Matrix<double, Rows, 6>& Jpose, const Eigen::Matrix<double, Rows, 3>& Jpoint) {
    const RobustLoss& loss = p_.vision().loss;
    const double s = r.squaredNorm();
    const double sw = std::sqrt(loss.weight(s));
    const Eigen::Matrix<double, Rows, 6> Jp = sw * Jpose;
    const Eigen::Matrix<double, Rows, 3> Jl = sw * Jpoint;
    const Eigen::Matrix<double, Rows, 1> rr = sw * r;
    sys_.pose(pair_idx_[d.pair0 + (d.point >= 0 ? a : pairOffset(l.obs.size(), a, a))]).noalias() +=
        Jp.transpose() * Jp;
    g_.segment<6>(15 * l.obs[a].keyframe).noalias() += Jp.transpose() * rr;
    Hkl_[d.obs0 + a].noalias() = Jp.transpose() * Jl;
    d.Hll.noalias() += Jl.transpose() * Jl;
    d.gl.noalias() += Jl.transpose() * rr;
    return 0.5 * loss.rho(s);
  }

  static std::size_t pairOffset(std::size_t m, std::size_t a, std::size_t b) {
    // index of (a, b), a <= b, in the row-major upper triangle of an m x m matrix
    return a * m - a * (a - 1) / 2 + (b - a);
  }

  Vec3 landmarkDamping(const LmLin& d) const {
    return o_.diagonal_damping ? Vec3(d.Hll.diagonal().cwiseMax(o_.min_diagonal)) : Vec3::Ones();
  }

  Mat3 dampedHll(const LmLin& d, double lambda) const {
    Mat3 H = d.Hll;
    H.diagonal() += lambda * landmarkDamping(d);
    return H;
  }

  // Decides whether a landmark takes part in this linearization (and re-triangulates it when
  // structureless or not yet initialized).
  bool activate(Landmark* l) {
    const VisionOptions& vo = p_.vision();
    const bool depth = l->hasDepth();
    if (depth && vo.model == VisionModel::kStructureless)
      throw std::invalid_argument("solve: a landmark has a depth observation but the vision model is structureless");
    if (depth && !l->has_point) {  // back-project the first RGB-D observation (Liu eq. 3 inverted)
      const Observation& o =
          *std::find_if(l->obs.begin(), l->obs.end(), [](const Observation& q) { return q.hasDepth(); });
      const NavState& x = p_.state(o.keyframe).nav;
      l->point = x.R * (vo.camera.R_BC * (o.depth * Vec3(o.uv.x(), o.uv.y(), 1.0)) + vo.camera.t_BC) + x.p;
      l->has_point = true;
    }
    if (vo.model == VisionModel::kStructureless || !l->has_point) return p_.triangulateLandmark(l);
    if (l->obs.size() < 2 && !depth) {
      l->status = LandmarkStatus::kTooFewViews;
      return false;
    }
    poses_.clear();
    uv_.clear();
    for (const Observation& o : l->obs) {
      if (!(pointInCamera(p_.state(o.keyframe).nav, vo.camera, l->point).z() > vo.triangulation.min_depth)) {
        l->status = LandmarkStatus::kBehindCamera;
        return false;
      }
      poses_.push_back(&p_.state(o.keyframe).nav);
      uv_.push_back(o.uv);
    }
    // The same activity rule as for structureless landmarks, so both models minimize the same cost; a
    // measured depth fixes the range without parallax.
    if (!depth && !(hasParallax(poses_, uv_, vo.camera, vo.triangulation.min_parallax_deg) &&
                    pointHasParallax(poses_, vo.camera, l->point, vo.triangulation.min_parallax_deg))) {
      l->status = LandmarkStatus::kDegenerate;
      return false;
    }
    l->status = LandmarkStatus::kActive;
    return true;
  }

  // Subtracts the Schur complement from the linearization's own blocks: when it is lambda-free
  // (structureless) or no step follows (reduced()).
  void schurIntoBlocks(double lambda) {
    schur(lambda, &g_reduced_, [this](int idx) { return sys_.pose(idx); });
  }

  // Subtracts each landmark's Schur complement (eqs. 45-46 for structureless landmarks, where the
  // projector Q = I - E (E^T E)^{-1} E^T gives F^T Q F = F^T F - F^T E (E^T E)^{-1} E^T F) from the
  // 6x6 pose blocks block(idx) and writes the reduced gradient.
  template <typename Block>
  void schur(double lambda, Eigen::VectorXd* g, Block block) {
    *g = g_;
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const LmLin& d = lm_[li];
      if (!d.active || d.point >= 0) continue;
      const auto& obs = lms_[li]->obs;
      const std::size_t m = obs.size();
      const Eigen::LDLT<Mat3> ldlt(dampedHll(d, lambda));
      const Mat3 A = ldlt.solve(Mat3::Identity());
      const Vec3 Agl = A * d.gl;
      std::size_t q = d.pair0;
      for (std::size_t a = 0; a < m; ++a) {
        const Mat63 Ta = Hkl_[d.obs0 + a] * A;
        g->segment<6>(15 * obs[a].keyframe).noalias() -= Hkl_[d.obs0 + a] * Agl;
        for (std::size_t b = a; b < m; ++b)
          block(pair_idx_[q++]).noalias() -= Ta * Hkl_[d.obs0 + b].transpose();
      }
    }
  }

  Problem& p_;
  const SolverOptions& o_;
  std::vector<char> kept_;  // per landmark (in lms_ order): a point variable
  std::vector<Landmark*> lms_;
  BlockSystem sys_;
  std::vector<BlockSystem::Point> points_;
  std::vector<Vec3> dpoints_;
  // Landmark model: per block of sys_, minus the landmarks' Schur complement at the step's lambda, kept
  // apart from the blocks (which other lambdas reuse); empty for structureless landmarks.
  std::vector<Mat6> schur_;
  Eigen::VectorXd g_, g_reduced_, D_;
  std::vector<LmLin> lm_;
  std::vector<Mat63> Hkl_;
  std::vector<int> pair_idx_;
  std::vector<const NavState*> poses_;
  std::vector<Vec2> uv_;
  int active_ = 0;
};

std::vector<KeyframeState> retractAll(const std::vector<KeyframeState>& xs, const Eigen::VectorXd& dx) {
  std::vector<KeyframeState> out(xs.size());
  for (std::size_t k = 0; k < xs.size(); ++k) out[k] = xs[k].retract(dx.segment<15>(15 * k));
  return out;
}

}  // namespace

SolveReport solve(Problem& problem, const SolverOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  SolveReport rep;
  auto finish = [&](SolveStatus s, const std::string& msg) {
    rep.status = s;
    rep.message = msg;
    rep.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return rep;
  };
  if (problem.numKeyframes() == 0) return finish(SolveStatus::kFailed, "no keyframes");
  Linearizer lin(problem, o, /*keep_points=*/true);
  double F = lin.linearize();
  rep.linearizations = 1;
  rep.initial_cost = rep.final_cost = F;
  rep.active_landmarks = lin.active();
  rep.inactive_landmarks = lin.inactive();
  if (!std::isfinite(F)) return finish(SolveStatus::kFailed, "non-finite initial cost");
  double lambda = o.gauss_newton ? 0.0 : o.initial_lambda, nu = 2.0;
  Eigen::VectorXd dx;
  std::vector<Vec3> dl, pts;
  while (rep.iterations < o.max_iterations) {
    ++rep.iterations;
    double predicted = 0.0;
    const bool ok = lin.step(lambda, &dx, &dl, &predicted);
    double Fn = kInf;
    std::vector<KeyframeState> xs;
    if (ok) {
      xs = retractAll(problem.states(), dx);
      Fn = lin.candidate(xs, dl, &pts);
    }
    if (o.gauss_newton) {
      if (!ok || !std::isfinite(Fn)) return finish(SolveStatus::kFailed, ok ? "non-finite cost" : "singular system");
    } else if (!ok || !std::isfinite(Fn) || Fn >= F) {
      // At the minimum to within the tolerance the model promises no more than round-off (the
      // re-triangulation of structureless landmarks then decides the sign of F - Fn), or the step is
      // below step_tol (a zero-residual minimum, where F itself is round-off): stop.
      if (ok && std::isfinite(Fn) &&
          (predicted < o.relative_cost_tol * F || dx.lpNorm<Eigen::Infinity>() < o.step_tol))
        return finish(SolveStatus::kConverged, "converged");
      lambda = (lambda > 0.0 ? lambda : o.initial_lambda) * nu;
      nu *= 2.0;
      if (lambda > o.max_lambda) return finish(SolveStatus::kNoDecrease, "no decrease at lambda = max_lambda");
      continue;
    } else {
      const double rho = predicted > 0.0 ? (F - Fn) / predicted : 1.0;
      lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
      nu = 2.0;
    }
    lin.accept(xs, pts);
    rep.final_cost = Fn;
    // Converged on this step: no relinearization (its Jacobians would not be used).
    if (F - Fn < o.relative_cost_tol * std::max(Fn, 1e-300) || dx.lpNorm<Eigen::Infinity>() < o.step_tol)
      return finish(SolveStatus::kConverged, "converged");
    F = lin.linearize();  // the active set may change here; F is the cost of the new linearization
    ++rep.linearizations;
    rep.final_cost = F;
    rep.active_landmarks = lin.active();
    rep.inactive_landmarks = lin.inactive();
    if (!std::isfinite(F)) return finish(SolveStatus::kFailed, "non-finite cost after relinearization");
  }
  return finish(SolveStatus::kMaxIterations, "max iterations");
}

double linearizeDense(Problem& problem, Eigen::MatrixXd* H, Eigen::VectorXd* g) {
  SolverOptions o;
  Linearizer lin(problem, o);
  const double cost = lin.linearize();
  *H = lin.reduced(g).dense();
  return cost;
}

Eigen::MatrixXd marginalCovariance(Problem& problem, const std::vector<int>& keyframes, const SolverOptions& o) {
  Linearizer lin(problem, o);
  lin.linearize();
  Eigen::VectorXd g;
  BlockSystem& sys = lin.reduced(&g);
  Eigen::MatrixXd cols;
  if (!sys.inverseColumns(keyframes, &cols))
    throw std::runtime_error("marginalCovariance: the information matrix is singular (gauge not fixed?)");
  Eigen::MatrixXd C(15 * keyframes.size(), 15 * keyframes.size());
  for (std::size_t a = 0; a < keyframes.size(); ++a) C.middleRows<15>(15 * a) = cols.middleRows<15>(15 * keyframes[a]);
  return 0.5 * (C + C.transpose());
}

}  // namespace previo
