#include "previo/init/sphere_constrained_lsq.h"

#include <gtest/gtest.h>

#include <Eigen/QR>

#include <random>

namespace previo {
namespace {

// Cost of the best y for a given G (the eliminated problem), by a direct least-squares solve.
double reducedCost(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Vec3& G) {
  const Eigen::MatrixXd AY = A.rightCols(A.cols() - 3);
  const Eigen::VectorXd rhs = b - A.leftCols(3) * G;
  const Eigen::VectorXd y = AY.colPivHouseholderQr().solve(rhs);
  return (AY * y - rhs).squaredNorm();
}

TEST(SphereConstrainedLsq, StationaryPointsSatisfyConstraintAndKktAndContainGlobalMinimum) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::MatrixXd A(18, 8);
    Eigen::VectorXd b(18);
    for (int r = 0; r < A.rows(); ++r) {
      for (int c = 0; c < A.cols(); ++c) A(r, c) = n01(rng);
      b[r] = 3.0 * n01(rng);
    }
    const double radius = 2.0;
    const auto pts = sphereConstrainedStationaryPoints(A, b, radius);
    ASSERT_GE(pts.size(), 2u);  // a continuous function on the sphere has a min and a max
    int minima = 0;
    for (const auto& p : pts) {
      const Vec3 G = p.x.head<3>();
      EXPECT_NEAR(G.norm(), radius, 1e-12);
      // KKT: A^T (A x - b) = nu [G; 0]
      const Eigen::VectorXd grad = A.transpose() * (A * p.x - b);
      EXPECT_LT((grad.head<3>() - p.multiplier * G).norm(), 1e-7 * (1 + grad.norm()));
      EXPECT_LT(grad.tail(5).norm(), 1e-8 * (1 + grad.norm()));
      minima += p.local_minimum;
    }
    EXPECT_GE(minima, 1);
    EXPECT_LE(minima, 2);  // at most one local non-global minimum (Martinez 1994)
    EXPECT_TRUE(pts.front().local_minimum);
    // The best point beats a dense sampling of the sphere (within 1e-9 relative).
    double best_sampled = 1e300;
    for (int k = 0; k < 4000; ++k) {
      const Vec3 G = radius * Vec3(n01(rng), n01(rng), n01(rng)).normalized();
      best_sampled = std::min(best_sampled, reducedCost(A, b, G));
    }
    EXPECT_LE(pts.front().cost, best_sampled * (1 + 1e-9));
  }
}

TEST(SphereConstrainedLsq, HardCaseGivesTwoZeroCostMinima) {
  // b = A x0 with A having a null vector n whose G part is nonzero: x0 + s n stays a zero-cost solution
  // and |G0 + s n_G| = radius at two values of s (Theorem 3's "two solutions").
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Eigen::MatrixXd A(12, 7);
  for (int r = 0; r < A.rows(); ++r)
    for (int c = 0; c < A.cols(); ++c) A(r, c) = n01(rng);
  Eigen::VectorXd n(7);
  for (int c = 0; c < 7; ++c) n[c] = n01(rng);
  n.normalize();
  A -= (A * n) * n.transpose();  // A n = 0
  Eigen::VectorXd x0(7);
  for (int c = 0; c < 7; ++c) x0[c] = n01(rng);
  x0.head<3>() *= 1.5 / x0.head<3>().norm();
  const auto pts = sphereConstrainedStationaryPoints(A, A * x0, 1.5);
  int zero = 0;
  bool found_x0 = false;
  for (const auto& p : pts) {
    if (p.cost < 1e-18 * x0.squaredNorm() + 1e-20) {
      ++zero;
      EXPECT_TRUE(p.local_minimum);
      found_x0 = found_x0 || (p.x - x0).norm() < 1e-8;
    }
  }
  EXPECT_EQ(zero, 2);
  EXPECT_TRUE(found_x0);
}

TEST(SphereConstrainedLsq, RejectsBadInput) {
  EXPECT_THROW(sphereConstrainedStationaryPoints(Eigen::MatrixXd::Ones(4, 2), Eigen::VectorXd::Ones(4), 1.0),
               std::invalid_argument);
  EXPECT_THROW(sphereConstrainedStationaryPoints(Eigen::MatrixXd::Ones(4, 4), Eigen::VectorXd::Ones(3), 1.0),
               std::invalid_argument);
  EXPECT_THROW(sphereConstrainedStationaryPoints(Eigen::MatrixXd::Ones(4, 4), Eigen::VectorXd::Ones(4), 0.0),
               std::invalid_argument);
}

}  // namespace
}  // namespace previo
