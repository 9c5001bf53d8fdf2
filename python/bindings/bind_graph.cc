// Back-end bindings: keyframe states, factors, vision options, Problem, the LM solver, covariances and
// the fixed-lag and incremental smoothers (C++: previo/graph/, previo/imu/imu_factor.h, bias_factor.h, previo/vision/).
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <map>
#include <optional>
#include <stdexcept>

#include "bindings.h"
#include "previo/graph/fixed_lag_smoother.h"
#include "previo/graph/incremental_smoother.h"
#include "previo/graph/prior_factor.h"
#include "previo/imu/bias_factor.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace previo::py {

namespace {
using IntArray = nb::ndarray<const int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using UvArray = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using DepthArray = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using WhiteningArray = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;

std::vector<std::pair<int, Vec2>> observationList(const IntArray& ids, const UvArray& uv) {
  if (uv.shape(1) != 2) throw nb::value_error("uv must have shape (N, 2)");
  if (ids.shape(0) != uv.shape(0)) throw nb::value_error("landmark_ids and uv must have the same length");
  std::vector<std::pair<int, Vec2>> out(ids.shape(0));
  for (std::size_t k = 0; k < ids.shape(0); ++k)
    out[k] = {static_cast<int>(ids(k)), Vec2(uv(k, 0), uv(k, 1))};
  return out;
}

// Per-observation whitening (N, 2, 2) as a list; empty if none was given.
std::vector<Mat2> whiteningList(const std::optional<WhiteningArray>& W, std::size_t n) {
  if (!W) return {};
  if (W->shape(0) != n || W->shape(1) != 2 || W->shape(2) != 2)
    throw nb::value_error("whitening must have shape (N, 2, 2), one matrix per observation");
  std::vector<Mat2> out(n);
  for (std::size_t k = 0; k < n; ++k) out[k] << (*W)(k, 0, 0), (*W)(k, 0, 1), (*W)(k, 1, 0), (*W)(k, 1, 1);
  return out;
}

// Residual and per-key Jacobians of a keyframe factor at the given states.
nb::tuple linearizeFactor(const KeyframeFactor& f, const std::vector<KeyframeState>& xs) {
  if (xs.size() != f.keys().size()) throw nb::value_error("one state per factor key is required");
  std::vector<const KeyframeState*> ptr;
  for (const auto& x : xs) ptr.push_back(&x);
  FactorResidual r;
  FactorJacobian J[kFactorMaxKeys];
  f.linearize(ptr.data(), &r, J);
  nb::list js;
  for (std::size_t k = 0; k < xs.size(); ++k) js.append(Eigen::MatrixXd(J[k]));
  return nb::make_tuple(Eigen::VectorXd(r), js);
}
}  // namespace

// The smoother API the pipeline uses, the same for the fixed-lag and the incremental smoother.
template <typename S>
void bindSmootherApi(nb::class_<S>& c) {
  c.def(
       "initialize",
       [](S& s, double t, const KeyframeState& x0, const Mat15& cov, std::optional<IntArray> ids,
          std::optional<UvArray> uv, std::optional<WhiteningArray> W) {
         if (ids.has_value() != uv.has_value())
           throw std::invalid_argument("initialize: give both landmark_ids and uv, or neither");
         const auto obs = ids ? observationList(*ids, *uv) : std::vector<std::pair<int, Vec2>>{};
         s.initialize(t, x0, cov, obs, whiteningList(W, obs.size()));
       },
       "t"_a, "x0"_a, "prior_covariance"_a, "landmark_ids"_a = nb::none(), "uv"_a = nb::none(),
       "whitening"_a = nb::none(), "First keyframe: estimate, prior covariance (15x15) and optionally its observations.")
      .def(
          "add_keyframe",
          [](S& s, double t, const PreintegratedImu& pim, const IntArray& ids, const UvArray& uv,
             std::optional<WhiteningArray> W, bool stationary) {
            const auto obs = observationList(ids, uv);
            return s.addKeyframe(t, pim, obs, whiteningList(W, obs.size()), stationary);
          },
          "t"_a, "pim"_a, "landmark_ids"_a, "uv"_a, "whitening"_a = nb::none(), "stationary"_a = false,
          "Next keyframe; whitening (N, 2, 2): per-observation W (see Problem.add_observation); stationary: "
          "a zero-velocity factor joins it (the options' zero_velocity_sigma).")
      .def("release_stationary", &S::releaseStationary, "t"_a,
           "Takes the zero-velocity factors off the keyframes at or after t (a late motion onset) and "
           "re-solves; returns how many were released.")
      .def("is_stationary", &S::isStationary, "keyframe_id"_a)
      // A copy: a reference would change under the caller at the next keyframe.
      .def_prop_ro("latest", [](const S& s) { return KeyframeEstimate(s.latest()); })
      .def("history", &S::history)
      .def("causal_history", &S::causalHistory)
      .def("latest_covariance", &S::latestCovariance)
      .def(
          "refine_frame",
          [](S& s, const PreintegratedImu& pim, const IntArray& ids, const UvArray& uv, std::optional<WhiteningArray> W) {
            const auto obs = observationList(ids, uv);
            return s.refineFrame(pim, obs, whiteningList(W, obs.size()));
          },
          "pim"_a, "landmark_ids"_a, "uv"_a, "whitening"_a = nb::none(),
          "Online estimate of a frame after the latest keyframe: IMU prediction `pim` from it, refined against "
          "the frame's observations of the smoother's points (docs/backend.md, \"The online estimate\").")
      .def_prop_ro("points", &S::points, "landmark id -> point p_W of the active landmarks near the latest keyframe")
      .def_prop_ro("num_resets", &S::numResets);
}


void bindGraph(nb::module_& m) {
  nb::class_<KeyframeState>(m, "KeyframeState",
                            "Back-end keyframe variable (R, p, v, b_a, b_g); tangent [dphi, dp, dv, db_a, db_g].")
      .def(nb::init<>())
      .def(
          "__init__",
          [](KeyframeState* s, const Mat3& R, const Vec3& p, const Vec3& v, const Vec3& ba, const Vec3& bg) {
            new (s) KeyframeState(NavState(R, p, v), ba, bg);
          },
          "R"_a, "p"_a, "v"_a, "bias_acc"_a, "bias_gyro"_a)
      .def_rw("nav", &KeyframeState::nav)
      .def_prop_rw("R", [](const KeyframeState& s) { return s.nav.R; }, [](KeyframeState& s, const Mat3& R) { s.nav.R = R; })
      .def_prop_rw("p", [](const KeyframeState& s) { return s.nav.p; }, [](KeyframeState& s, const Vec3& p) { s.nav.p = p; })
      .def_prop_rw("v", [](const KeyframeState& s) { return s.nav.v; }, [](KeyframeState& s, const Vec3& v) { s.nav.v = v; })
      .def_rw("bias_acc", &KeyframeState::ba)
      .def_rw("bias_gyro", &KeyframeState::bg)
      .def("retract", &KeyframeState::retract, "delta"_a)
      .def("local", &KeyframeState::local, "other"_a);

  nb::class_<KeyframeFactor>(m, "KeyframeFactor", "Factor on keyframes (whitened residual, 15-column Jacobians).")
      .def_prop_ro("keys", &KeyframeFactor::keys)
      .def_prop_ro("dim", &KeyframeFactor::dim)
      .def("linearize", &linearizeFactor, "states"_a, "(whitened residual, [Jacobian per key]) at the states.")
      .def(
          "residual",
          [](const KeyframeFactor& f, const std::vector<KeyframeState>& xs) {
            return Eigen::VectorXd(nb::cast<Eigen::VectorXd>(linearizeFactor(f, xs)[0]));
          },
          "states"_a, "Whitened residual.");

  nb::class_<ImuFactor, KeyframeFactor>(m, "ImuFactor", "Preintegrated IMU factor, Forster eq. (37), on x_i, b_i, x_j.")
      .def(nb::init<int, int, const PreintegratedImu&>(), "i"_a, "j"_a, "pim"_a)
      .def(
          "evaluate",
          [](const ImuFactor& f, const KeyframeState& xi, const KeyframeState& xj) {
            FactorJacobian Ji, Jj;
            const Vec9 r = f.evaluate(xi, xj, &Ji, &Jj);
            return nb::make_tuple(r, Eigen::MatrixXd(Ji), Eigen::MatrixXd(Jj));
          },
          "xi"_a, "xj"_a, "Unwhitened residual [r_R, r_p, r_v] and its 9x15 Jacobians wrt x_i, x_j.")
      .def_prop_ro("sqrt_information", [](const ImuFactor& f) { return Mat9(f.sqrtInformation()); });
  nb::class_<BiasRandomWalkFactor, KeyframeFactor>(m, "BiasRandomWalkFactor", "Bias random walk, Forster eq. (40).")
      .def(nb::init<int, int, double, const ImuParams&>(), "i"_a, "j"_a, "dt"_a, "params"_a);
  nb::class_<PriorFactor, KeyframeFactor>(m, "PriorFactor", "Prior on one keyframe: r = W local(x0, x).")
      .def_static("pose", &PriorFactor::pose, "key"_a, "prior"_a, "sigma_rot"_a, "sigma_pos"_a)
      .def_static("velocity", &PriorFactor::velocity, "key"_a, "prior"_a, "sigma_vel"_a)
      .def_static("bias", &PriorFactor::bias, "key"_a, "prior"_a, "sigma_acc"_a, "sigma_gyro"_a)
      .def_static("from_covariance", &PriorFactor::fromCovariance, "key"_a, "prior"_a, "covariance"_a);

  nb::class_<CameraExtrinsics>(m, "CameraExtrinsics", "T_BC: camera pose in the body frame.")
      .def(nb::init<>())
      .def(
          "__init__",
          [](CameraExtrinsics* c, const Mat3& R, const Vec3& t) { new (c) CameraExtrinsics{R, t}; }, "R_BC"_a, "t_BC"_a)
      .def_rw("R_BC", &CameraExtrinsics::R_BC)
      .def_rw("t_BC", &CameraExtrinsics::t_BC);

  nb::enum_<LossKind>(m, "LossKind").value("NONE", LossKind::kNone).value("HUBER", LossKind::kHuber).value("CAUCHY", LossKind::kCauchy);
  nb::enum_<VisionModel>(m, "VisionModel")
      .value("LANDMARK", VisionModel::kLandmark)
      .value("STRUCTURELESS", VisionModel::kStructureless);

  nb::class_<VisionOptions>(m, "VisionOptions", "Camera, measurement noise, robust loss and landmark model.")
      .def(nb::init<>())
      .def_rw("camera", &VisionOptions::camera)
      .def_rw("sigma", &VisionOptions::sigma, "std of a normalized image coordinate")
      .def_rw("depth_sigma", &VisionOptions::depth_sigma, "std of a measured depth [m] (RGB-D observations)")
      .def_prop_rw("loss", [](const VisionOptions& o) { return o.loss.kind; }, [](VisionOptions& o, LossKind k) { o.loss.kind = k; })
      .def_prop_rw("loss_threshold", [](const VisionOptions& o) { return o.loss.c; }, [](VisionOptions& o, double c) { o.loss.c = c; },
                   "robust loss threshold in sigmas")
      .def_rw("model", &VisionOptions::model)
      .def_prop_rw("min_parallax_deg", [](const VisionOptions& o) { return o.triangulation.min_parallax_deg; },
                   [](VisionOptions& o, double v) { o.triangulation.min_parallax_deg = v; })
      .def_prop_rw("min_depth", [](const VisionOptions& o) { return o.triangulation.min_depth; },
                   [](VisionOptions& o, double v) { o.triangulation.min_depth = v; });

  nb::enum_<SolveStatus>(m, "SolveStatus")
      .value("CONVERGED", SolveStatus::kConverged)
      .value("MAX_ITERATIONS", SolveStatus::kMaxIterations)
      .value("NO_DECREASE", SolveStatus::kNoDecrease)
      .value("FAILED", SolveStatus::kFailed);
  nb::class_<SolverOptions>(m, "SolverOptions", "Levenberg-Marquardt / Gauss-Newton options.")
      .def(nb::init<>())
      .def_rw("max_iterations", &SolverOptions::max_iterations)
      .def_rw("gauss_newton", &SolverOptions::gauss_newton)
      .def_rw("initial_lambda", &SolverOptions::initial_lambda)
      .def_rw("diagonal_damping", &SolverOptions::diagonal_damping)
      .def_rw("max_lambda", &SolverOptions::max_lambda)
      .def_rw("relative_cost_tol", &SolverOptions::relative_cost_tol)
      .def_rw("step_tol", &SolverOptions::step_tol)
      .def_rw("dense_max_dim", &SolverOptions::dense_max_dim)
      .def_rw("schur_max_views", &SolverOptions::schur_max_views);
  nb::class_<SolveReport>(m, "SolveReport", "Per-solve report.")
      .def_ro("status", &SolveReport::status)
      .def_ro("iterations", &SolveReport::iterations)
      .def_ro("linearizations", &SolveReport::linearizations)
      .def_ro("initial_cost", &SolveReport::initial_cost)
      .def_ro("final_cost", &SolveReport::final_cost)
      .def_ro("time_s", &SolveReport::time_s)
      .def_ro("active_landmarks", &SolveReport::active_landmarks)
      .def_ro("inactive_landmarks", &SolveReport::inactive_landmarks)
      .def_ro("message", &SolveReport::message)
      .def("__repr__", [](const SolveReport& r) {
        return std::string("SolveReport(status=") + toString(r.status) + ", iterations=" + std::to_string(r.iterations) +
               ", initial_cost=" + std::to_string(r.initial_cost) + ", final_cost=" + std::to_string(r.final_cost) +
               ", time_s=" + std::to_string(r.time_s) + ")";
      });

  nb::class_<Problem>(m, "Problem", "MAP problem over keyframes with IMU/bias/prior factors and vision tracks.")
      .def(nb::init<const VisionOptions&>(), "vision"_a = VisionOptions())
      .def("add_keyframe", &Problem::addKeyframe, "initial"_a, "Adds a keyframe variable; returns its index.")
      .def("add_factor", &Problem::addFactor, "factor"_a)
      .def("add_observation", nb::overload_cast<int, int, const Vec2&, const Mat2&>(&Problem::addObservation),
           "landmark_id"_a, "keyframe"_a, "uv"_a, "W"_a = Mat2::Identity(),
           "W: whitening relative to vision.sigma (the residual enters as W r / sigma).")
      .def("add_observation", nb::overload_cast<int, int, const Vec2&, double>(&Problem::addObservation),
           "landmark_id"_a, "keyframe"_a, "uv"_a, "depth"_a,
           "RGB-D observation (u, v, d), d = depth z_C [m] > 0 (Liu eqs. 3-6); landmark model only.")
      .def(
          "add_observations",
          [](Problem& p, int keyframe, const IntArray& ids, const UvArray& uv, std::optional<WhiteningArray> W) {
            const auto obs = observationList(ids, uv);
            const auto Ws = whiteningList(W, obs.size());
            for (std::size_t k = 0; k < obs.size(); ++k)
              p.addObservation(obs[k].first, keyframe, obs[k].second, Ws.empty() ? Mat2::Identity() : Ws[k]);
          },
          "keyframe"_a, "landmark_ids"_a, "uv"_a, "whitening"_a = nb::none(),
          "All observations of one keyframe: ids (N,), uv (N, 2), optional whitening (N, 2, 2).")
      .def(
          "add_rgbd_observations",
          [](Problem& p, int keyframe, const IntArray& ids, const UvArray& uv, const DepthArray& depth) {
            const auto obs = observationList(ids, uv);
            if (depth.shape(0) != obs.size()) throw nb::value_error("landmark_ids and depth must have the same length");
            for (std::size_t k = 0; k < obs.size(); ++k)
              p.addObservation(obs[k].first, keyframe, obs[k].second, depth(k));
          },
          "keyframe"_a, "landmark_ids"_a, "uv"_a, "depth"_a,
          "All RGB-D observations of one keyframe: ids (N,), uv (N, 2), depth (N,) [m] (landmark model only).")
      .def("set_landmark_point", &Problem::setLandmarkPoint, "landmark_id"_a, "p_W"_a)
      .def_prop_ro("num_keyframes", &Problem::numKeyframes)
      .def("state", &Problem::state, "k"_a)
      .def("set_state", &Problem::setState, "k"_a, "x"_a)
      .def_prop_ro("states", &Problem::states)
      .def("cost", &Problem::cost)
      .def(
          "landmark_points",
          [](const Problem& p) {
            std::map<int, Vec3> out;
            for (const auto& kv : p.landmarks())
              if (kv.second.status == LandmarkStatus::kActive) out[kv.first] = kv.second.point;
            return out;
          },
          "Active landmarks' points (after a solve).")
      .def(
          "landmark_status",
          [](const Problem& p) {
            std::map<int, std::string> out;
            for (const auto& kv : p.landmarks()) out[kv.first] = toString(kv.second.status);
            return out;
          },
          "Status of each landmark at the last linearization.")
      .def(
          "triangulate_landmarks",
          [](Problem& p) {
            std::map<int, Vec3> out;
            for (auto& kv : p.mutableLandmarks())
              if (p.triangulateLandmark(&kv.second)) out[kv.first] = kv.second.point;
            return out;
          },
          "Triangulates every landmark at the current keyframe states; returns the points that succeed.");

  m.def("solve", &solve, "problem"_a, "options"_a = SolverOptions(),
        "Levenberg-Marquardt (or Gauss-Newton) on the manifold; updates the problem in place.");
  m.def("marginal_covariance", &marginalCovariance, "problem"_a, "keyframes"_a, "options"_a = SolverOptions(),
        "Marginal covariance (15k x 15k) of the keyframes at the current values.");

  nb::class_<FixedLagOptions>(m, "FixedLagOptions")
      .def(nb::init<>())
      .def_rw("window", &FixedLagOptions::window)
      .def_rw("initial_span_s", &FixedLagOptions::initial_span_s)
      .def_rw("solver", &FixedLagOptions::solver)
      .def_rw("marginalize_landmarks", &FixedLagOptions::marginalize_landmarks)
      .def_rw("max_speed", &FixedLagOptions::max_speed)
      .def_rw("zero_velocity_sigma", &FixedLagOptions::zero_velocity_sigma);
  nb::class_<FixedLagUpdate>(m, "FixedLagUpdate")
      .def_ro("report", &FixedLagUpdate::report)
      .def_ro("reset", &FixedLagUpdate::reset)
      .def_ro("marginalize_time_s", &FixedLagUpdate::marginalize_time_s);
  nb::class_<FrameRefinement>(m, "FrameRefinement", "Motion-only refinement of a frame (graph/frame_refinement.h).")
      .def_ro("x", &FrameRefinement::x)
      .def_ro("covariance", &FrameRefinement::covariance, "9x9 of [dphi, dp, dv]")
      .def_ro("used", &FrameRefinement::used)
      .def_ro("inliers", &FrameRefinement::inliers)
      .def_ro("iterations", &FrameRefinement::iterations);
  nb::class_<KeyframeEstimate>(m, "KeyframeEstimate")
      .def_ro("id", &KeyframeEstimate::id)
      .def_ro("t", &KeyframeEstimate::t)
      .def_ro("x", &KeyframeEstimate::x);
  nb::class_<FixedLagSmoother> fixed_lag(m, "FixedLagSmoother", "Sliding-window smoother with Schur-complement marginalization.");
  fixed_lag.def(nb::init<const VisionOptions&, const FixedLagOptions&>(), "vision"_a, "options"_a = FixedLagOptions())
      .def("window", &FixedLagSmoother::window);
  bindSmootherApi(fixed_lag);

  nb::class_<EliminationStats>(m, "EliminationStats", "What an update of the Bayes tree re-eliminated (graph/bayes_tree.h).")
      .def_ro("cliques", &EliminationStats::cliques)
      .def_ro("nodes", &EliminationStats::nodes)
      .def_ro("factors", &EliminationStats::factors)
      .def_ro("max_dim", &EliminationStats::max_dim)
      .def_ro("regularized", &EliminationStats::regularized);
  nb::class_<IncrementalOptions>(m, "IncrementalOptions")
      .def(nb::init<>())
      .def_rw("relinearize_threshold", &IncrementalOptions::relinearize_threshold)
      .def_rw("reobserved_relinearize_threshold", &IncrementalOptions::reobserved_relinearize_threshold)
      .def_rw("wildfire_threshold", &IncrementalOptions::wildfire_threshold)
      .def_rw("passes", &IncrementalOptions::passes)
      .def_rw("zero_velocity_sigma", &IncrementalOptions::zero_velocity_sigma)
      .def_rw("cached_keyframes", &IncrementalOptions::cached_keyframes)
      .def_rw("report_keyframes", &IncrementalOptions::report_keyframes);
  nb::class_<IncrementalUpdate>(m, "IncrementalUpdate")
      .def_ro("report", &IncrementalUpdate::report)
      .def_ro("reset", &IncrementalUpdate::reset)
      .def_ro("elimination", &IncrementalUpdate::elimination)
      .def_ro("relinearized", &IncrementalUpdate::relinearized)
      .def_ro("solved", &IncrementalUpdate::solved)
      .def_ro("passes", &IncrementalUpdate::passes)
      .def_ro("time_s", &IncrementalUpdate::time_s);
  nb::class_<IncrementalSmoother> full(m, "IncrementalSmoother",
                                       "Incremental smoother over the whole run (Bayes tree, iSAM2-like; "
                                       "docs/incremental_smoothing.md).");
  full.def(nb::init<const VisionOptions&, const IncrementalOptions&>(), "vision"_a, "options"_a = IncrementalOptions())
      .def("converge", &IncrementalSmoother::converge, "max_passes"_a = 20, "tol"_a = 1e-10,
           "Relinearizes and re-solves the whole tree until no step exceeds tol; returns the passes made.")
      .def("problem", &IncrementalSmoother::problem, "The same graph as a batch Problem at the current estimates.")
      .def_prop_ro("num_keyframes", &IncrementalSmoother::numKeyframes)
      .def_prop_ro("num_landmarks", &IncrementalSmoother::numLandmarks)
      .def_prop_ro("num_cliques", [](const IncrementalSmoother& s) { return s.tree().numCliques(); })
      .def_prop_ro("stored_values", [](const IncrementalSmoother& s) { return s.tree().storedValues(); },
                   "doubles held by the Bayes tree (conditionals, cached separator information, factors)");
  bindSmootherApi(full);
}

}  // namespace previo::py
