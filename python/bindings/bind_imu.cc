#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <optional>
#include <stdexcept>

#include "bindings.h"
#include "previo/imu/preintegrated_imu.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace previo::py {

namespace {
using Array = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;

void checkRows(const Array& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw nb::value_error((std::string(name) + " must have shape (N, 3)").c_str());
}

void integrateBatch(PreintegratedImu& pim, const Array& acc, const Array& gyro, const double* dt,
                    std::size_t dt_count) {
  checkRows(acc, "acc");
  checkRows(gyro, "gyro");
  if (acc.shape(0) != gyro.shape(0)) throw nb::value_error("acc and gyro must have the same number of rows");
  pim.integrateBatch(acc.data(), gyro.data(), dt, acc.shape(0), dt_count);
}
}  // namespace

void bindImu(nb::module_& m) {
  nb::class_<ImuParams>(m, "ImuParams",
                        "IMU noise model: continuous-time densities (Kalibr/EuRoC units) and gravity "
                        "magnitude; world z up, g_W = (0, 0, -gravity).")
      .def(nb::init<double, double, double, double, double>(), "gyro_noise_density"_a,
           "accel_noise_density"_a, "gyro_random_walk"_a, "accel_random_walk"_a, "gravity"_a = 9.81)
      .def_ro("gyro_noise_density", &ImuParams::gyro_noise_density, "sigma_g [rad/s/sqrt(Hz)]")
      .def_ro("accel_noise_density", &ImuParams::accel_noise_density, "sigma_a [m/s^2/sqrt(Hz)]")
      .def_ro("gyro_random_walk", &ImuParams::gyro_random_walk, "sigma_bg [rad/s^2/sqrt(Hz)]")
      .def_ro("accel_random_walk", &ImuParams::accel_random_walk, "sigma_ba [m/s^3/sqrt(Hz)]")
      .def_ro("gravity", &ImuParams::gravity, "|g| [m/s^2]")
      .def_prop_ro("gravity_vector", &ImuParams::gravityVector, "(0, 0, -gravity)")
      .def("__repr__", [](const ImuParams& p) {
        return "ImuParams(gyro_noise_density=" + std::to_string(p.gyro_noise_density) +
               ", accel_noise_density=" + std::to_string(p.accel_noise_density) +
               ", gyro_random_walk=" + std::to_string(p.gyro_random_walk) +
               ", accel_random_walk=" + std::to_string(p.accel_random_walk) +
               ", gravity=" + std::to_string(p.gravity) + ")";
      });

  nb::class_<PreintegratedImu>(m, "PreintegratedImu",
                               "On-manifold IMU preintegration (Forster et al. eqs. 25-36).")
      .def(
          "__init__",
          [](PreintegratedImu* self, const ImuParams& params, std::optional<Vec3> ba, std::optional<Vec3> bg) {
            new (self) PreintegratedImu(params, ba.value_or(Vec3::Zero()), bg.value_or(Vec3::Zero()));
          },
          "params"_a, "bias_acc"_a = nb::none(), "bias_gyro"_a = nb::none())
      .def("integrate", &PreintegratedImu::integrate, "acc"_a, "gyro"_a, "dt"_a,
           "Integrates one sample held for dt seconds. Raises ValueError outside dt in [1e-9, 3600] s, "
           "|acc| <= 1e6 m/s^2, |gyro| <= 1e4 rad/s, leaving the object unchanged.")
      .def(
          "integrate_batch",
          [](PreintegratedImu& pim, const Array& acc, const Array& gyro, double dt) {
            integrateBatch(pim, acc, gyro, &dt, 1);
          },
          "acc"_a, "gyro"_a, "dt"_a)
      .def(
          "integrate_batch",
          [](PreintegratedImu& pim, const Array& acc, const Array& gyro, const Array& dt) {
            if (dt.ndim() != 1 || dt.shape(0) != acc.shape(0))
              throw nb::value_error("dt must be a scalar or have shape (N,)");
            integrateBatch(pim, acc, gyro, dt.data(), dt.shape(0));
          },
          "acc"_a, "gyro"_a, "dt"_a,
          "Integrates N samples: acc, gyro (N, 3), dt scalar or (N,). All rows are checked first; a bad "
          "row raises ValueError naming it and leaves the object unchanged.")
      .def(
          "reset",
          [](PreintegratedImu& pim, std::optional<Vec3> ba, std::optional<Vec3> bg) {
            pim.reset(ba.value_or(pim.biasAcc()), bg.value_or(pim.biasGyro()));
          },
          "bias_acc"_a = nb::none(), "bias_gyro"_a = nb::none(),
          "Empties the deltas; a bias given here becomes the new linearization point (None keeps it).")
      .def_prop_ro("params", &PreintegratedImu::params)
      .def_prop_ro("bias_acc", [](const PreintegratedImu& p) { return Vec3(p.biasAcc()); })
      .def_prop_ro("bias_gyro", [](const PreintegratedImu& p) { return Vec3(p.biasGyro()); })
      .def_prop_ro("delta_R", [](const PreintegratedImu& p) { return Mat3(p.deltaR()); })
      .def_prop_ro("delta_v", [](const PreintegratedImu& p) { return Vec3(p.deltaV()); })
      .def_prop_ro("delta_p", [](const PreintegratedImu& p) { return Vec3(p.deltaP()); })
      .def_prop_ro("delta_t", &PreintegratedImu::deltaT)
      .def_prop_ro("covariance", [](const PreintegratedImu& p) { return Mat9(p.covariance()); },
                   "9x9 preintegration noise covariance, error order [rot, pos, vel].")
      .def_prop_ro("bias_jacobian", &PreintegratedImu::biasJacobian,
                   "9x6 d(delta)/d(bias): rows [rot, pos, vel], columns [b_a, b_g].")
      .def(
          "corrected",
          [](const PreintegratedImu& p, const Vec3& ba, const Vec3& bg) {
            const ImuDeltas d = p.corrected(ba, bg);
            return std::make_tuple(d.R, d.v, d.p);
          },
          "bias_acc"_a, "bias_gyro"_a, "(dR, dv, dp) at a new bias by the first-order update, eq. (36).")
      .def(
          "predict",
          [](const PreintegratedImu& p, const Mat3& R, const Vec3& pos, const Vec3& v, const Vec3& ba,
             const Vec3& bg) {
            const NavState x = p.predict(NavState(R, pos, v), ba, bg);
            return std::make_tuple(x.R, x.p, x.v);
          },
          "R"_a, "p"_a, "v"_a, "bias_acc"_a, "bias_gyro"_a,
          "(R_j, p_j, v_j) predicted from state i and a bias, with the bias-corrected deltas.")
      .def("predict_state", &PreintegratedImu::predict, "state"_a, "bias_acc"_a, "bias_gyro"_a);
}

}  // namespace previo::py
