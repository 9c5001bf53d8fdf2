#include <nanobind/eigen/dense.h>
#include <nanobind/stl/tuple.h>

#include "bindings.h"
#include "previo/geometry/nav_state.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace previo::py {

void bindGeometry(nb::module_& m) {
  m.def("hat", &hat, "w"_a, "[w]x, the skew-symmetric matrix of w (Forster eq. 1).");
  m.def("vee", &vee, "W"_a, "Inverse of hat (antisymmetric part of W).");
  m.def("so3_exp", &expSO3, "phi"_a, "Exp: R^3 -> SO(3), Rodrigues (eq. 3).");
  m.def("so3_log", &logSO3, "R"_a, "Log: SO(3) -> R^3, angle in [0, pi] (eq. 5).");
  m.def("right_jacobian", &rightJacobian, "phi"_a, "Right Jacobian J_r(phi) of SO(3) (eq. 8).");
  m.def("right_jacobian_inverse", &rightJacobianInverse, "phi"_a, "Inverse right Jacobian (eq. 9).");
  m.def("nearest_rotation", &nearestRotation, "M"_a, "Closest rotation to M in Frobenius norm.");

  nb::class_<NavState>(m, "NavState",
                       "Navigation state (R_WB, p_WB, v_WB); retraction R Exp(dphi), p + R dp, v + dv.")
      .def(nb::init<>())
      .def(nb::init<const Mat3&, const Vec3&, const Vec3&>(), "R"_a, "p"_a, "v"_a)
      .def_rw("R", &NavState::R)
      .def_rw("p", &NavState::p)
      .def_rw("v", &NavState::v)
      .def("retract", &NavState::retract, "delta"_a, "x [+] delta, tangent order [dphi, dp, dv].")
      .def("local", &NavState::local, "other"_a, "Inverse of retract: self.retract(self.local(o)) == o.")
      .def("__repr__", [](const NavState& x) {
        return "NavState(p=[" + std::to_string(x.p.x()) + ", " + std::to_string(x.p.y()) + ", " +
               std::to_string(x.p.z()) + "], v=[" + std::to_string(x.v.x()) + ", " +
               std::to_string(x.v.y()) + ", " + std::to_string(x.v.z()) + "])";
      });
}

}  // namespace previo::py
