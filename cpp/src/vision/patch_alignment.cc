#include "previo/vision/patch_alignment.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace previo {

namespace {

constexpr double kMinStepSq = 0.03 * 0.03;  // converged when the step is below 0.03 px

double textureOf(const Eigen::Matrix4d& H) {
  const Eigen::Matrix2d Hbb = H.bottomRightCorner<2, 2>() + 1e-9 * Eigen::Matrix2d::Identity();
  const Eigen::Matrix2d S =
      H.topLeftCorner<2, 2>() - H.topRightCorner<2, 2>() * Hbb.inverse() * H.bottomLeftCorner<2, 2>();
  // Smallest eigenvalue of the symmetric 2 x 2 S.
  const double mean = 0.5 * (S(0, 0) + S(1, 1)), half = 0.5 * (S(0, 0) - S(1, 1));
  const double lambda = mean - std::sqrt(half * half + S(0, 1) * S(0, 1));
  return std::sqrt(std::max(lambda, 0.0) / kPatchPixels);
}

}  // namespace

PatchJacobian templateJacobian(const BorderedPatch& P) {
  PatchJacobian J;
  for (int i = 1; i <= kPatch; ++i)
    for (int j = 1; j <= kPatch; ++j) {
      const int k = (i - 1) * kPatch + (j - 1);
      J(k, 0) = 0.5 * (P(i, j + 1) - P(i, j - 1));
      J(k, 1) = 0.5 * (P(i + 1, j) - P(i - 1, j));
      J(k, 2) = P(i, j);
      J(k, 3) = 1.0;
    }
  return J;
}

double patchTexture(const BorderedPatch& P) {
  const PatchJacobian J = templateJacobian(P);
  return textureOf(J.transpose() * J);
}

PatchTemplate prepareTemplate(const BorderedPatch& P, double min_texture) {
  const PatchJacobian J = templateJacobian(P);
  const Eigen::Matrix4d H = J.transpose() * J;
  PatchTemplate t;
  t.T = J.col(2);
  t.textured = textureOf(H) >= min_texture;
  if (t.textured)
    t.step = H.partialPivLu().inverse() * J.transpose();
  else
    t.step.setZero();
  return t;
}

PatchVector translatedPatch(const GreyImageView& img, const Eigen::Vector2d& u) {
  const double half = 0.5 * (kPatch - 1);
  const double x = u.x() - half, y = u.y() - half;
  // The block's corner kept inside the image; fmax maps NaN to 0.
  const double x0 = std::fmin(std::fmax(std::floor(x), 0.0), img.width - kPatch - 1.0);
  const double y0 = std::fmin(std::fmax(std::floor(y), 0.0), img.height - kPatch - 1.0);
  const double fx = x - x0, fy = y - y0;
  const std::uint8_t* B = img.data + static_cast<std::ptrdiff_t>(y0) * img.width + static_cast<std::ptrdiff_t>(x0);
  double rows[kPatch + 1][kPatch];  // interpolated along x, then along y
  for (int r = 0; r <= kPatch; ++r) {
    const std::uint8_t* b = B + static_cast<std::ptrdiff_t>(r) * img.width;
    for (int c = 0; c < kPatch; ++c) {
      const double v0 = b[c], v1 = b[c + 1];
      rows[r][c] = v0 + fx * (v1 - v0);
    }
  }
  PatchVector out;
  for (int r = 0; r < kPatch; ++r)
    for (int c = 0; c < kPatch; ++c) out(r * kPatch + c) = rows[r][c] + fy * (rows[r + 1][c] - rows[r][c]);
  return out;
}

double zncc(const PatchVector& a, const PatchVector& b) {
  const PatchVector za = a.array() - a.mean(), zb = b.array() - b.mean();
  const double den = std::sqrt(za.squaredNorm() * zb.squaredNorm());
  return den > 1e-9 ? za.dot(zb) / den : 0.0;
}

PatchAlignment alignPatch(const GreyImageView& img, const PatchTemplate& tpl, const Eigen::Vector2d& start,
                          const PatchRegion& region, int iterations) {
  const double half = 0.5 * (kPatch - 1);
  const Eigen::Vector2d lo(region.x_min + half, region.y_min + half), hi(region.x_max - half, region.y_max - half);
  auto inside = [&](const Eigen::Vector2d& u) { return (u.array() >= lo.array()).all() && (u.array() <= hi.array()).all(); };
  PatchAlignment out;
  out.u = start;
  if (tpl.textured) {
    for (int it = 0; it < iterations; ++it) {
      const bool in = inside(out.u);
      const Eigen::Vector2d step = tpl.step.topRows<2>() * (translatedPatch(img, out.u) - tpl.T);
      out.u -= step;
      if (step.squaredNorm() < kMinStepSq) {
        out.converged = in;
        break;
      }
      if (!in) break;
    }
    out.converged = out.converged && inside(out.u);
  }
  const PatchVector I = translatedPatch(img, out.u);
  out.ncc = zncc(I, tpl.T);
  const Eigen::Vector2d ab = tpl.step.bottomRows<2>() * (I - tpl.T);
  out.gain = 1.0 + ab(0);
  out.offset = ab(1);
  return out;
}

}  // namespace previo
