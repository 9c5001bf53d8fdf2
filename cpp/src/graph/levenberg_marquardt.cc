#include "previo/graph/levenberg_marquardt.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "previo/graph/block_system.h"
#include "previo/vision/landmark_block.h"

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
    std::size_t max_obs = 0;
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const std::size_t m = lms_[li]->obs.size();
      max_obs = std::max(max_obs, m);
      lm_[li].model = &LandmarkBlock::of(p.vision(), *lms_[li]);
      lm_[li].obs0 = nobs;
      lm_[li].pair0 = npairs;
      if (kept_[li]) lm_[li].point = npoints++;
      if (!kept_[li] && lm_[li].model->isVariable()) variables_ = true;
      nobs += m;
      npairs += kept_[li] ? m : m * (m + 1) / 2;  // a point variable needs only its diagonal pose blocks
    }
    points_.resize(npoints);
    Hkl_.resize(nobs);
    Hpp_.resize(max_obs);
    gp_.resize(max_obs);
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
    FactorJacobian J[kFactorMaxKeys];
    const KeyframeState* xs[kFactorMaxKeys];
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
    active_ = 0;
    LandmarkBlocks blocks;
    blocks.H_pp = Hpp_.data();
    blocks.g_p = gp_.data();
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      Landmark& l = *lms_[li];
      LmLin& d = lm_[li];
      d.active = d.model->activate(vo, states, &l);
      if (!d.active && d.point >= 0)  // an inactive point variable must not couple to its poses
        std::fill(Hkl_.begin() + d.obs0, Hkl_.begin() + d.obs0 + l.obs.size(), Mat63::Zero());
      if (!d.active) continue;
      ++active_;
      blocks.H_pl = &Hkl_[d.obs0];
      cost += d.model->linearize(vo, states, l, &blocks);
      d.Hll = blocks.H_ll;
      d.gl = blocks.g_l;
      for (std::size_t a = 0; a < l.obs.size(); ++a) {
        sys_.pose(pair_idx_[d.pair0 + (d.point >= 0 ? a : pairOffset(l.obs.size(), a, a))]) += Hpp_[a];
        g_.segment<6>(15 * l.obs[a].keyframe) += gp_[a];
      }
    }
    D_ = o_.diagonal_damping ? Eigen::VectorXd(sys_.diagonal().cwiseMax(o_.min_diagonal))
                             : Eigen::VectorXd::Ones(sys_.dim());
    // Re-triangulated landmarks' Schur complements are lambda-free: into the blocks, once.
    schur(0.0, false, &g_free_, [this](int idx) { return sys_.pose(idx); }, g_);
    return cost;
  }

  // Solves the damped reduced system; writes the keyframe step, the landmark steps (point variables of
  // the step) and the decrease predicted by the quadratic model. False if the system is not positive
  // definite.
  bool step(double lambda, Eigen::VectorXd* dx, std::vector<Vec3>* dl, double* predicted) {
    // The blocks hold the system with the re-triangulated landmarks eliminated (lambda-free); the point
    // variables' Schur complements at this lambda are kept apart in schur_ (empty if there are none).
    if (variables_) {
      schur_.assign(sys_.numBlocks(), Mat6::Zero());
      schur(lambda, true, &g_reduced_, [this](int idx) -> Mat6& { return schur_[idx]; }, g_free_);
    } else {
      g_reduced_ = g_free_;
    }
    // Landmarks kept as point variables of the factorization: undamped if re-triangulated (not stepped).
    // An inactive one enters as an identity block without couplings, so its step is zero.
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const LmLin& d = lm_[li];
      if (d.point < 0) continue;
      points_[d.point] = d.active ? BlockSystem::Point{d.model->isVariable() ? dampedHll(d, lambda) : d.Hll, -d.gl,
                                                       &Hkl_[d.obs0]}
                                  : BlockSystem::Point{Mat3::Identity(), Vec3::Zero(), &Hkl_[d.obs0]};
    }
    const Eigen::VectorXd damping = lambda * D_;
    if (!sys_.solve(damping, -g_reduced_, dx, schur_, points_, &dpoints_)) return false;
    // Decrease of the damped quadratic model, 1/2 h^T (lambda D h - g) over h = (dx, dl) and the gradient
    // g = (g_free, g_l) of the system with the re-triangulated landmarks eliminated exactly: point
    // variables' terms are added below, and the re-triangulated landmarks kept as point variables
    // (absent from g_free) add 1/2 (H_lx dx)^T H_ll^-1 g_l.
    *predicted = 0.5 * dx->dot(damping.cwiseProduct(*dx) - g_free_);
    dl->assign(lms_.size(), Vec3::Zero());
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const LmLin& d = lm_[li];
      const bool variable = d.model->isVariable();
      if (!d.active || (!variable && d.point < 0)) continue;
      auto Hlx_dx = [&] {  // H_lx dx
        Vec3 v = Vec3::Zero();
        for (std::size_t a = 0; a < lms_[li]->obs.size(); ++a)
          v.noalias() += Hkl_[d.obs0 + a].transpose() * dx->segment<6>(15 * lms_[li]->obs[a].keyframe);
        return v;
      };
      if (!variable) {
        *predicted += 0.5 * Hlx_dx().dot(d.Hll.ldlt().solve(d.gl));
        continue;
      }
      // Back-substitution of the Schur complement: dl = -(H_ll + lambda D_l)^-1 (g_l + H_lx dx).
      (*dl)[li] = d.point >= 0 ? dpoints_[d.point] : Vec3(-dampedHll(d, lambda).ldlt().solve(d.gl + Hlx_dx()));
      const Vec3 Dl = lambda * landmarkDamping(d);
      *predicted += 0.5 * (*dl)[li].dot(Dl.cwiseProduct((*dl)[li]) - d.gl);
    }
    return dx->allFinite();
  }

  // Cost at x [+] dx with each active landmark's point after the step (LandmarkBlock::backSubstitute),
  // over the active set of the last linearization. Writes the new points.
  double candidate(const std::vector<KeyframeState>& xs, const std::vector<Vec3>& dl, std::vector<Vec3>* pts) {
    Problem& p = p_;
    std::vector<KeyframeState> saved = p.states();
    p.mutableStates() = xs;
    double cost = p.keyframeFactorCost() + p.priorCost();
    p.mutableStates() = std::move(saved);
    const VisionOptions& vo = p.vision();
    pts->resize(lms_.size());
    for (std::size_t li = 0; li < lms_.size() && std::isfinite(cost); ++li) {
      const LmLin& d = lm_[li];
      if (!d.active) continue;
      if (!d.model->backSubstitute(vo, xs, *lms_[li], dl[li], &(*pts)[li])) return kInf;
      cost += d.model->cost(vo, xs, *lms_[li], (*pts)[li]);
    }
    return cost;
  }

  void accept(const std::vector<KeyframeState>& xs, const std::vector<Vec3>& pts) {
    p_.mutableStates() = xs;
    for (std::size_t li = 0; li < lms_.size(); ++li)
      if (lm_[li].active) lms_[li]->point = pts[li];
  }

  // Reduced system without damping (for marginalization and covariances): the point variables' Schur
  // complements are added to the blocks, so no step may follow.
  BlockSystem& reduced(Eigen::VectorXd* g) {
    if (!points_.empty()) throw std::logic_error("Linearizer::reduced: the system has point variables");
    schur(0.0, true, g, [this](int idx) { return sys_.pose(idx); }, g_free_);
    return sys_;
  }

  int active() const { return active_; }
  int inactive() const { return static_cast<int>(lms_.size()) - active_; }

 private:
  struct LmLin {
    const LandmarkBlock* model = nullptr;
    std::size_t obs0 = 0, pair0 = 0;
    int point = -1;  // index of its point variable, or -1 (eliminated first)
    bool active = false;
    Mat3 Hll;
    Vec3 gl;
  };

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

  // *g = g0 minus the Schur complements of the active eliminated landmarks whose point is (variables) or
  // is not (re-triangulated) a variable of the step: for re-triangulated landmarks eqs. (45)-(46), where
  // the projector Q = I - E (E^T E)^{-1} E^T gives F^T Q F = F^T F - F^T E (E^T E)^{-1} E^T F; the Hessian
  // parts are subtracted from the 6x6 pose blocks block(idx).
  template <typename Block>
  void schur(double lambda, bool variables, Eigen::VectorXd* g, Block block, const Eigen::VectorXd& g0) {
    *g = g0;
    for (std::size_t li = 0; li < lms_.size(); ++li) {
      const LmLin& d = lm_[li];
      if (!d.active || d.point >= 0 || d.model->isVariable() != variables) continue;
      const auto& obs = lms_[li]->obs;
      const std::size_t m = obs.size();
      const Eigen::LDLT<Mat3> ldlt(variables ? dampedHll(d, lambda) : d.Hll);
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
  // Per block of sys_, minus the point variables' Schur complements at the step's lambda, kept apart
  // from the blocks (which other lambdas reuse); empty if no eliminated landmark is a point variable.
  std::vector<Mat6> schur_;
  bool variables_ = false;  // some eliminated landmark is a point variable of the step
  // Gradients: full, with the re-triangulated landmarks eliminated, and reduced at the step's lambda.
  Eigen::VectorXd g_, g_free_, g_reduced_, D_;
  std::vector<LmLin> lm_;
  std::vector<Mat63> Hkl_;  // H_pl of every observation, landmark after landmark
  std::vector<Mat6> Hpp_;   // one landmark's H_pp and g_p (LandmarkBlock::linearize)
  std::vector<Vec6> gp_;
  std::vector<int> pair_idx_;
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
  // Nothing is factored: the dense path's pattern, without the sparse path's symbolic analysis.
  SolverOptions o;
  o.dense_max_dim = std::numeric_limits<int>::max();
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
  Eigen::MatrixXd C;
  if (!sys.marginal(keyframes, &C))
    throw std::runtime_error("marginalCovariance: the information matrix is singular (gauge not fixed?)");
  return C;
}

}  // namespace previo
