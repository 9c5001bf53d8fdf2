// min |A x - b|^2 subject to |x_0:3| = radius (Martinelli eq. 17 with x_0:3 = G): every stationary
// point. The unconstrained block y = x_3: is eliminated (y = A_y^+ (b - A_G G)), leaving
// min G^T M G - 2 m^T G s.t. |G| = radius, M = A_G^T P A_G, m = A_G^T P b, P = I - A_y A_y^+.
// Lagrange: (M - nu I) G = m, |G| = radius. The multipliers nu are the real eigenvalues of the 6x6
// linearization of the quadratic eigenvalue problem (M - nu I)^2 y = m m^T y / radius^2 (the roots of
// the secular equation sum_k m_k^2 / (d_k - nu)^2 = radius^2), plus the "hard case" nu = d_k when m has
// no component along the k-th eigenvector of M (noise-free data with a null direction of Xi).
#pragma once
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "previo/geometry/types.h"

namespace previo {

struct SphereStationaryPoint {
  Eigen::VectorXd x;       // [G, y]
  double cost = 0.0;       // |A x - b|^2
  double multiplier = 0.0; // nu with (M - nu I) G = m
  bool local_minimum = false;  // (M - nu I) is PSD on the tangent plane of the sphere at G
};

// Orthonormal basis (3x2) of the plane orthogonal to the unit vector u: the tangent plane of the sphere.
inline Eigen::Matrix<double, 3, 2> sphereTangentBasis(const Vec3& u) {
  const Vec3 a = u.x() * u.x() < 0.81 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 e1 = u.cross(a).normalized();
  Eigen::Matrix<double, 3, 2> T;
  T << e1, u.cross(e1);
  return T;
}

// Sorted by cost. Throws std::invalid_argument if A has fewer than 3 columns or rows != b.size().
std::vector<SphereStationaryPoint> sphereConstrainedStationaryPoints(const Eigen::MatrixXd& A,
                                                                     const Eigen::VectorXd& b, double radius);

}  // namespace previo
