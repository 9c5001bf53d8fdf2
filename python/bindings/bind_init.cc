// previo._core bindings of the closed-form initialization (cpp/include/previo/init/); the Python API
// over them is previo.init.
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <optional>
#include <stdexcept>

#include "bindings.h"
#include "previo/init/closed_form.h"
#include "previo/init/sphere_constrained_lsq.h"
#include "previo/init/xi_system.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace previo::py {

namespace {
using Array3 = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;

CameraExtrinsics camera(const Mat3& R_BC, const Vec3& t_BC) {
  CameraExtrinsics c;
  c.R_BC = R_BC;
  c.t_BC = t_BC;
  return c;
}

void checkShape(const Array3& a, std::size_t n, std::size_t d1, std::size_t d2, const char* name) {
  if (a.ndim() != 3 || a.shape(0) != n || a.shape(1) != d1 || a.shape(2) != d2)
    throw nb::value_error((std::string(name) + " must have shape (" + std::to_string(n) + ", " + std::to_string(d1) +
                           ", " + std::to_string(d2) + ")").c_str());
}

Mat3 mat3At(const Array3& a, std::size_t j) { return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(a.data() + 9 * j); }

const char* countName(SolutionCount c) {
  return c == SolutionCount::Unique ? "unique" : c == SolutionCount::Two ? "two" : "infinite";
}

Eigen::MatrixXd features(const ClosedFormSolution& s) {
  Eigen::MatrixXd F(s.features.size(), 3);
  for (std::size_t i = 0; i < s.features.size(); ++i) F.row(i) = s.features[i].transpose();
  return F;
}
}  // namespace

void bindInit(nb::module_& m) {
  nb::class_<InitWindow>(m, "InitWindow",
                         "Measurements of the closed form in the body frame at the first frame: per frame t, "
                         "C_{T_in}^{t_j} (R), S_j of eq. (9), bias Jacobians and camera-frame bearings.")
      .def_static(
          "from_arrays",
          [](const Eigen::VectorXd& t, const Array3& R, const RowMatX3& S, const Array3& bearings,
             std::optional<Array3> dR_dbg, std::optional<Array3> dS_dba, std::optional<Array3> dS_dbg,
             const Vec3& bias_acc, const Vec3& bias_gyro) {
            const std::size_t n = t.size();
            checkShape(R, n, 3, 3, "R");
            if (static_cast<std::size_t>(S.rows()) != n) throw nb::value_error("S must have shape (n, 3)");
            if (bearings.ndim() != 3 || bearings.shape(0) != n || bearings.shape(2) != 3)
              throw nb::value_error("bearings must have shape (n, N_f, 3)");
            if (dR_dbg) checkShape(*dR_dbg, n, 3, 3, "dR_dbg");
            if (dS_dba) checkShape(*dS_dba, n, 3, 3, "dS_dba");
            if (dS_dbg) checkShape(*dS_dbg, n, 3, 3, "dS_dbg");
            const std::size_t nf = bearings.shape(1);
            InitWindow w;
            w.bias_acc = bias_acc;
            w.bias_gyro = bias_gyro;
            for (std::size_t j = 0; j < n; ++j) {
              InitFrame f;
              f.t = t[j];
              f.R = mat3At(R, j);
              f.S = S.row(j).transpose();
              if (dR_dbg) f.dR_dbg = mat3At(*dR_dbg, j);
              if (dS_dba) f.dS_dba = mat3At(*dS_dba, j);
              if (dS_dbg) f.dS_dbg = mat3At(*dS_dbg, j);
              for (std::size_t i = 0; i < nf; ++i) f.bearings.push_back(Eigen::Map<const Vec3>(bearings.data() + 3 * (j * nf + i)));
              w.frames.push_back(std::move(f));
            }
            validateWindow(w);
            return w;
          },
          "t"_a, "R"_a, "S"_a, "bearings"_a, "dR_dbg"_a = nb::none(), "dS_dba"_a = nb::none(),
          "dS_dbg"_a = nb::none(), "bias_acc"_a = Vec3::Zero(), "bias_gyro"_a = Vec3::Zero())
      .def_static(
          "preintegrate",
          [](const ImuParams& params, const Eigen::VectorXd& imu_t, const RowMatX3& acc, const RowMatX3& gyro,
             const Eigen::VectorXd& frame_t, const RowMatX3& bearings, const Vec3& ba, const Vec3& bg) {
            return preintegrateWindow(params, imu_t, acc, gyro, frame_t, bearings, ba, bg);
          },
          "params"_a, "imu_t"_a, "acc"_a, "gyro"_a, "frame_t"_a, "bearings"_a, "bias_acc"_a = Vec3::Zero(),
          "bias_gyro"_a = Vec3::Zero(),
          "From raw IMU samples (zero-order hold) and camera times [s]; bearings (n_i * N_f, 3) frame-major.")
      .def_prop_ro("n_frames", &InitWindow::numFrames)
      .def_prop_ro("n_features", &InitWindow::numFeatures)
      .def_prop_ro("t", [](const InitWindow& w) {
        Eigen::VectorXd t(w.numFrames());
        for (int j = 0; j < w.numFrames(); ++j) t[j] = w.frames[j].t;
        return t;
      })
      .def_prop_ro("S", [](const InitWindow& w) {
        RowMatX3 S(w.numFrames(), 3);
        for (int j = 0; j < w.numFrames(); ++j) S.row(j) = w.frames[j].S.transpose();
        return S;
      })
      .def("rotation", [](const InitWindow& w, int j) { return Mat3(w.frames.at(j).R); }, "j"_a,
           "C_{T_in}^{t_j}: body at t_j -> body at t_1.")
      .def_ro("bias_acc", &InitWindow::bias_acc)
      .def_ro("bias_gyro", &InitWindow::bias_gyro);

  nb::class_<Resolvability>(m, "Resolvability", "Null space of Xi and the case of Theorem 3.")
      .def_ro("nullity", &Resolvability::nullity)
      .def_prop_ro("count", [](const Resolvability& r) { return std::string(countName(r.count)); },
                   "'unique', 'two' or 'infinite'")
      .def_ro("reason", &Resolvability::reason)
      .def_ro("singular_values", &Resolvability::singular_values)
      .def_ro("null_space", &Resolvability::null_space)
      .def_ro("gravity_component", &Resolvability::gravity_component, "|Pi n| when nullity == 1")
      .def("__repr__", [](const Resolvability& r) {
        return "Resolvability(nullity=" + std::to_string(r.nullity) + ", count='" + countName(r.count) + "')";
      });

  nb::class_<ClosedFormSolution>(m, "ClosedFormSolution")
      .def_ro("G", &ClosedFormSolution::G, "gravity in the body frame at t_1, |G| = g")
      .def_ro("V", &ClosedFormSolution::V, "velocity in the body frame at t_1")
      .def_ro("bias_acc", &ClosedFormSolution::bias_acc)
      .def_ro("bias_gyro", &ClosedFormSolution::bias_gyro)
      .def_prop_ro("features", &features, "(N_f, 3) F^i in the body frame at t_1")
      .def_ro("depths", &ClosedFormSolution::depths, "(n_i, N_f) lambda_j^i")
      .def_ro("X", &ClosedFormSolution::X)
      .def_ro("cost", &ClosedFormSolution::cost, "|Xi X - S|^2 [m^2]")
      .def_ro("multiplier", &ClosedFormSolution::multiplier)
      .def_ro("local_minimum", &ClosedFormSolution::local_minimum)
      .def_ro("positive_depths", &ClosedFormSolution::positive_depths);

  nb::class_<ClosedFormResult>(m, "ClosedFormResult")
      .def_ro("resolvability", &ClosedFormResult::resolvability)
      .def_ro("solutions", &ClosedFormResult::solutions, "admissible solutions, best first")
      .def_ro("stationary_points", &ClosedFormResult::stationary_points);

  m.def(
      "init_build_xi",
      [](const InitWindow& w, const Mat3& R_BC, const Vec3& t_BC, bool acc_bias) {
        const XiSystem s = buildXi(w, camera(R_BC, t_BC), acc_bias);
        return std::make_pair(s.Xi, s.S);
      },
      "window"_a, "R_BC"_a, "t_BC"_a, "acc_bias"_a = false, "(Xi, S) of eqs. (13)-(16).");
  m.def(
      "init_resolvability",
      [](const InitWindow& w, const Mat3& R_BC, const Vec3& t_BC, bool acc_bias, double tol) {
        return analyzeResolvability(buildXi(w, camera(R_BC, t_BC), acc_bias), tol);
      },
      "window"_a, "R_BC"_a, "t_BC"_a, "acc_bias"_a = false, "rel_tol"_a = 1e-9);
  m.def(
      "init_solve_closed_form",
      [](const InitWindow& w, const Mat3& R_BC, const Vec3& t_BC, double gravity, bool acc_bias, bool refine_bg,
         int max_iterations, double null_tolerance) {
        ClosedFormOptions o;
        o.gravity = gravity;
        o.estimate_acc_bias = acc_bias;
        o.refine_gyro_bias = refine_bg;
        o.max_iterations = max_iterations;
        o.null_tolerance = null_tolerance;
        return solveClosedForm(w, camera(R_BC, t_BC), o);
      },
      "window"_a, "R_BC"_a, "t_BC"_a, "gravity"_a = 9.81, "estimate_acc_bias"_a = false,
      "refine_gyro_bias"_a = false, "max_iterations"_a = 20, "null_tolerance"_a = 1e-9);
  m.def(
      "sphere_constrained_lsq",
      [](const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double radius) {
        nb::list out;
        for (const SphereStationaryPoint& p : sphereConstrainedStationaryPoints(A, b, radius))
          out.append(nb::make_tuple(p.x, p.cost, p.multiplier, p.local_minimum));
        return out;
      },
      "A"_a, "b"_a, "radius"_a,
      "Every stationary point of min |A x - b|^2 s.t. |x[:3]| = radius, by cost: [(x, cost, nu, local_min)].");
  m.def(
      "init_residual_gyro_bias_jacobian",
      [](const InitWindow& w, const Mat3& R_BC, const Vec3& t_BC, bool acc_bias, const Eigen::VectorXd& X,
         const Vec3& dbg) {
        const XiSystem s = buildXi(w, camera(R_BC, t_BC), acc_bias, dbg);
        return std::make_pair(Eigen::VectorXd(s.Xi * X - s.S),
                              xiResidualGyroBiasJacobian(w, camera(R_BC, t_BC), acc_bias, X, dbg));
      },
      "window"_a, "R_BC"_a, "t_BC"_a, "acc_bias"_a, "X"_a, "dbg"_a,
      "(residual Xi(dbg) X - S(dbg), its Jacobian in dbg).");
}

}  // namespace previo::py
