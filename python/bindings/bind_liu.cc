// Liu's report (docs/liu.md): Euler angles (appendix A), Euler-angle preintegration (Algorithms 1-3) and
// its factor (eqs. 15-30), the naive full-rate VIN factor (eqs. 31-33). C++: previo/imu/euler_*.h,
// previo/naive/. The Python API over them is previo.liu.
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/tuple.h>

#include <optional>
#include <string>

#include "bindings.h"
#include "previo/imu/euler_imu_factor.h"
#include "previo/naive/naive_chain.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace previo::py {

namespace {
using Array = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;

void checkRows(const Array& a, const char* name, std::size_t n) {
  if (a.ndim() != 2 || a.shape(1) != 3 || a.shape(0) != n)
    throw nb::value_error((std::string(name) + " must have shape (N, 3) with the same N as dt").c_str());
}
}  // namespace

void bindLiu(nb::module_& m) {
  nb::exception<GimbalLockError>(m, "GimbalLockError", PyExc_ValueError);

  m.def("euler_to_rotation", &eulerToRotation, "A"_a, "R(A) = R_x(alpha) R_y(beta) R_z(gamma) (Liu A.1), = R_WB^T.");
  m.def("rotation_to_euler", &rotationToEuler, "R"_a, "Inverse of euler_to_rotation, beta in [-pi/2, pi/2].");
  m.def("euler_rate_matrix", &eulerRateMatrix, "A"_a, "E(A) of Liu A.2: omega_B = E(A) dA/dt.");
  m.def(
      "euler_rate_matrix_inverse",
      [](const Vec3& A, double min_cos_beta) { return eulerRateMatrixInverse(A, min_cos_beta, "euler_rate_matrix_inverse"); },
      "A"_a, "min_cos_beta"_a = kDefaultMinCosBeta, "E(A)^{-1}; raises GimbalLockError if |cos beta| < min_cos_beta.");

  nb::class_<EulerPreintegratedImu>(m, "EulerPreintegratedImu",
                                    "Euler-angle preintegration (Lupton & Sukkarieh; Liu Algorithms 1-3), order "
                                    "[Delta p, Delta v, Delta A].")
      .def(
          "__init__",
          [](EulerPreintegratedImu* self, const ImuParams& params, std::optional<Vec3> ba, std::optional<Vec3> bg,
             double min_cos_beta) {
            new (self) EulerPreintegratedImu(params, ba.value_or(Vec3::Zero()), bg.value_or(Vec3::Zero()), min_cos_beta);
          },
          "params"_a, "bias_acc"_a = nb::none(), "bias_gyro"_a = nb::none(), "min_cos_beta"_a = kDefaultMinCosBeta)
      .def("integrate", &EulerPreintegratedImu::integrate, "acc"_a, "gyro"_a, "dt"_a,
           "One sample held for dt. Raises GimbalLockError (a ValueError) when beta of Delta A reaches the "
           "gimbal-lock margin, ValueError on bad input; the object is then unchanged.")
      .def(
          "integrate_batch",
          [](EulerPreintegratedImu& pim, const Array& acc, const Array& gyro, const Array& dt) {
            if (dt.ndim() != 1) throw nb::value_error("dt must have shape (N,)");
            const std::size_t n = dt.shape(0);
            checkRows(acc, "acc", n);
            checkRows(gyro, "gyro", n);
            EulerPreintegratedImu next = pim;
            for (std::size_t k = 0; k < n; ++k)
              next.integrate(Eigen::Map<const Vec3>(acc.data() + 3 * k), Eigen::Map<const Vec3>(gyro.data() + 3 * k),
                             dt.data()[k]);
            pim = next;
          },
          "acc"_a, "gyro"_a, "dt"_a, "N samples (acc, gyro (N, 3), dt (N,)); all or nothing on error.")
      .def_prop_ro("delta_p", [](const EulerPreintegratedImu& p) { return Vec3(p.deltaP()); })
      .def_prop_ro("delta_v", [](const EulerPreintegratedImu& p) { return Vec3(p.deltaV()); })
      .def_prop_ro("delta_A", [](const EulerPreintegratedImu& p) { return Vec3(p.deltaA()); })
      .def_prop_ro("delta_R", [](const EulerPreintegratedImu& p) { return Mat3(p.deltaRotation()); },
                   "R(Delta A)^T: rotation from the current body frame to the first.")
      .def_prop_ro("delta_t", &EulerPreintegratedImu::deltaT)
      .def_prop_ro("num_samples", &EulerPreintegratedImu::numSamples)
      .def_prop_ro("delta", &EulerPreintegratedImu::delta, "[Delta p, Delta v, Delta A]")
      .def_prop_ro("covariance", [](const EulerPreintegratedImu& p) { return Mat9(p.covariance()); },
                   "9x9, order [p, v, A].")
      .def_prop_ro("bias_jacobian", [](const EulerPreintegratedImu& p) { return Mat96(p.biasJacobian()); },
                   "9x6 d delta / d [b_a, b_g].")
      .def_prop_ro("bias_acc", [](const EulerPreintegratedImu& p) { return Vec3(p.biasAcc()); })
      .def_prop_ro("bias_gyro", [](const EulerPreintegratedImu& p) { return Vec3(p.biasGyro()); })
      .def_prop_ro("min_cos_beta", &EulerPreintegratedImu::minCosBeta)
      .def("corrected", &EulerPreintegratedImu::corrected, "bias_acc"_a, "bias_gyro"_a,
           "First-order bias-corrected [Delta p, Delta v, Delta A] (Liu section 3.1).");

  nb::class_<EulerImuFactor, KeyframeFactor>(m, "EulerImuFactor",
                                             "Euler-angle preintegration factor (Liu eqs. 15-30), residual [r_p, r_v, r_A].")
      .def(nb::init<int, int, const EulerPreintegratedImu&>(), "i"_a, "j"_a, "pim"_a)
      .def(
          "evaluate",
          [](const EulerImuFactor& f, const KeyframeState& xi, const KeyframeState& xj) {
            FactorJacobian Ji, Jj;
            const Vec9 r = f.evaluate(xi, xj, &Ji, &Jj);
            return nb::make_tuple(r, Eigen::MatrixXd(Ji), Eigen::MatrixXd(Jj));
          },
          "xi"_a, "xj"_a, "Unwhitened residual and its 9x15 Jacobians; raises GimbalLockError.");

  nb::class_<NaiveImuFactor, KeyframeFactor>(m, "NaiveImuFactor",
                                             "Naive full-rate VIN per-sample factor (Liu eqs. 31-33), residual [r_w, r_a, r_p].")
      .def(nb::init<int, int, const Vec3&, const Vec3&, double, const ImuParams&, double>(), "k"_a, "k1"_a, "acc"_a,
           "gyro"_a, "dt"_a, "params"_a, "sigma_p"_a = kDefaultNaiveSigmaP)
      .def(
          "evaluate",
          [](const NaiveImuFactor& f, const KeyframeState& xk, const KeyframeState& xk1) {
            FactorJacobian Jk, Jk1;
            const Vec9 r = f.evaluate(xk, xk1, &Jk, &Jk1);
            return nb::make_tuple(r, Eigen::MatrixXd(Jk), Eigen::MatrixXd(Jk1));
          },
          "xk"_a, "xk1"_a);

  m.def(
      "add_naive_imu_chain",
      [](Problem& problem, int first, const Array& acc, const Array& gyro, const Array& dt, const ImuParams& params,
         double sigma_p) {
        if (dt.ndim() != 1) throw nb::value_error("dt must have shape (N,)");
        const std::size_t n = dt.shape(0);
        checkRows(acc, "acc", n);
        checkRows(gyro, "gyro", n);
        addNaiveImuChain(problem, first, acc.data(), gyro.data(), dt.data(), n, params, sigma_p);
      },
      "problem"_a, "first"_a, "acc"_a, "gyro"_a, "dt"_a, "params"_a, "sigma_p"_a = kDefaultNaiveSigmaP,
      "Adds NaiveImuFactor + BiasRandomWalkFactor for samples k between states first + k and first + k + 1.");
}

}  // namespace previo::py
