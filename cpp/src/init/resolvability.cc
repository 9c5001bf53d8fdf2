#include "previo/init/resolvability.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <string>

#include "previo/linalg/dense_decompositions.h"

namespace previo {

namespace {
std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

// Degenerate layouts that explain an infinite case, read back from the depth columns of Xi (mu_j^i is
// stored with a minus sign in the rows of frame j, mu_1^i in every row of feature i).
Eigen::Vector3d mu(const XiSystem& s, int j, int i) {
  return s.Xi.block<3, 1>(3 * ((j == 0 ? 0 : j - 1) * s.n_features + i), s.depthColumn(j, i));
}

std::string layoutHints(const XiSystem& s) {
  if (s.n_frames < 2) return "";
  std::string out;
  for (int i = 0; i < s.n_features; ++i) {  // no parallax: lambda_1^i is free along its own ray
    bool parallel = true;
    for (int j = 1; j < s.n_frames && parallel; ++j) parallel = mu(s, 0, i).cross(mu(s, j, i)).norm() < 1e-9;
    if (parallel) out += "; feature " + std::to_string(i) + ": all bearings parallel (no parallax, its depth is free)";
  }
  for (int j = 0; j < s.n_frames; ++j)
    for (int a = 0; a < s.n_features; ++a)
      for (int b = a + 1; b < s.n_features; ++b)
        if (mu(s, j, a).cross(mu(s, j, b)).norm() < 1e-9)
          return out + "; features " + std::to_string(a) + " and " + std::to_string(b) +
                 " have parallel bearings in frame " + std::to_string(j) + " (Property 2, condition 2)";
  return out;
}
}  // namespace

Resolvability analyzeResolvability(const XiSystem& s, double rel_tol) {
  Resolvability out;
  const Eigen::Index cols = s.Xi.cols();
  const std::string shape = "Xi is " + std::to_string(s.Xi.rows()) + "x" + std::to_string(cols) + " (n_i = " +
                            std::to_string(s.n_frames) + ", N_f = " + std::to_string(s.n_features) + ")";
  Eigen::MatrixXd V;
  int rank = 0;
  if (s.Xi.rows() > 0) {
    linalg::SingularValuesAndV svd = linalg::singularValuesAndV(s.Xi);
    out.singular_values = svd.values;
    const double smax = out.singular_values.size() ? out.singular_values[0] : 0.0;
    for (Eigen::Index k = 0; k < out.singular_values.size(); ++k)
      if (out.singular_values[k] > rel_tol * smax) ++rank;
    V = std::move(svd.V);
  } else {
    V = Eigen::MatrixXd::Identity(cols, cols);
  }
  out.nullity = static_cast<int>(cols) - rank;
  out.null_space = V.rightCols(out.nullity);
  if (out.nullity == 0) {
    out.count = SolutionCount::Unique;
    out.reason = "N(Xi) = {0}: unique solution (Theorem 3); " + shape;
  } else if (out.nullity == 1) {
    out.gravity_component = out.null_space.col(0).head<3>().norm();
    if (out.gravity_component > 1e-6) {
      out.count = SolutionCount::Two;
      out.reason = "dim N(Xi) = 1 and |Pi n| = " + fmt(out.gravity_component) +
                   " != 0: two solutions (Theorem 3); " + shape;
    } else {
      out.count = SolutionCount::Infinite;
      out.reason = "dim N(Xi) = 1 but |Pi n| = " + fmt(out.gravity_component) +
                   " = 0: the null direction leaves G free of the constraint (constant speed, Property 6), "
                   "infinite solutions; " + shape + layoutHints(s);
    }
  } else {
    out.count = SolutionCount::Infinite;
    std::string why;
    if (s.n_frames <= 2) why = "; n_i <= 2 gives dim N(Xi) >= 3 (Property 1)";
    else if (s.n_frames == 3 && s.n_features == 1) why = "; n_i = 3 with N_f = 1: 6 equations, 9 unknowns";
    why += layoutHints(s);
    out.reason = "dim N(Xi) = " + std::to_string(out.nullity) + " >= 2: infinite solutions (Theorem 3); " + shape + why;
  }
  return out;
}

Resolvability analyzeReducedResolvability(const ReducedXi& red, double rel_tol) {
  Resolvability out;
  const XiSystem& L = red.layout;
  const std::string shape = "reduced system of n_i = " + std::to_string(L.n_frames) + ", N_f = " +
                            std::to_string(L.n_features);
  const linalg::SymmetricEigen es = linalg::symmetricEigen(red.N);
  const Eigen::Index k = red.N.rows();
  out.singular_values = es.values.cwiseMax(0.0).cwiseSqrt().reverse();
  const double smax = out.singular_values[0];
  int rank = 0;
  // The normal equations square the condition number: null singular values come out at ~sqrt(eps) smax.
  const double tol = std::max(rel_tol, 1e-7);
  for (Eigen::Index l = 0; l < k; ++l) rank += out.singular_values[l] > tol * smax;
  const int null_y = static_cast<int>(k) - rank;
  out.null_space = es.vectors.leftCols(null_y);
  out.nullity = null_y + red.no_parallax;
  const std::string np = red.no_parallax ? "; " + std::to_string(red.no_parallax) +
                                               " feature(s) with all bearings parallel (no parallax, depth free)"
                                         : "";
  if (L.n_frames <= 2 || (L.n_frames == 3 && L.n_features == 1)) {
    out.count = SolutionCount::Infinite;  // Property 1 and Table I: the reduced count would hide the depth nullity
    out.nullity = std::max(out.nullity, 3);
    out.reason = "n_i = " + std::to_string(L.n_frames) + ", N_f = " + std::to_string(L.n_features) +
                 ": infinite solutions (Property 1: n_i <= 2 gives dim N(Xi) >= 3; n_i = 3 with N_f = 1: 6 "
                 "equations, 9 unknowns)";
  } else if (out.nullity == 0) {
    out.count = SolutionCount::Unique;
    out.reason = "N(Xi) = {0}: unique solution (Theorem 3); " + shape;
  } else if (out.nullity == 1 && null_y == 1) {
    out.gravity_component = out.null_space.col(0).head<3>().norm();
    const bool two = out.gravity_component > 1e-6;
    out.count = two ? SolutionCount::Two : SolutionCount::Infinite;
    out.reason = "dim N(Xi) = 1 and |Pi n| = " + fmt(out.gravity_component) +
                 (two ? " != 0: two solutions (Theorem 3); " : " = 0: infinite solutions (constant speed, Property 6); ") +
                 shape;
  } else {
    out.count = SolutionCount::Infinite;
    out.reason = "dim N(Xi) = " + std::to_string(out.nullity) + " >= 2: infinite solutions (Theorem 3); " + shape + np;
  }
  return out;
}

}  // namespace previo
