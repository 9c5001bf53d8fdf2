// Inverse-compositional alignment of an 8 x 8 patch's position with an affine brightness model (SVO's
// feature alignment; docs/frontend.md, Re-observation). Model I(x + u) = (1 + a) T(x) + b; the Jacobian
// [dT/dx, dT/dy, T, 1] of the template (central differences on its one-pixel border) and H^-1 J^T are the
// template's, computed once; per iteration u <- u - du. Acceptance uses the zero-mean NCC of the aligned
// patch with the template. A patch without texture, that leaves its region or diverges is reported as not
// converged, never an error.
#pragma once
#include <cmath>
#include <cstddef>
#include <Eigen/Core>
#include <cstdint>

namespace previo {

constexpr int kPatch = 8;                    // side of the aligned patch [px]
constexpr int kPatchPixels = kPatch * kPatch;
constexpr int kBorderedPatch = kPatch + 2;   // with a one-pixel border for the template gradient

using BorderedPatch = Eigen::Matrix<double, kBorderedPatch, kBorderedPatch, Eigen::RowMajor>;
using PatchVector = Eigen::Matrix<double, kPatchPixels, 1>;  // inner pixels, row by row
using PatchJacobian = Eigen::Matrix<double, kPatchPixels, 4>;

// A row-major 8-bit grey image, not owned.
struct GreyImageView {
  const std::uint8_t* data = nullptr;
  int width = 0, height = 0;
};

// Bilinear sample of a row-major image of width x height pixels at (x, y), clamped to [0, width - 1.001]
// x [0, height - 1.001] (so the last row and column are read with weight 0.999; NaN maps to 0). For the
// 8-bit images and the float reference tiles alike.
template <class Pixel>
double sampleClamped(const Pixel* data, int width, int height, double x, double y) {
  x = std::fmin(std::fmax(x, 0.0), width - 1.001);
  y = std::fmin(std::fmax(y, 0.0), height - 1.001);
  const double x0 = std::floor(x), y0 = std::floor(y), fx = x - x0, fy = y - y0;
  const Pixel* v = data + static_cast<std::ptrdiff_t>(y0) * width + static_cast<std::ptrdiff_t>(x0);
  return (double(v[0]) * (1 - fx) + double(v[1]) * fx) * (1 - fy) +
         (double(v[width]) * (1 - fx) + double(v[width + 1]) * fx) * fy;
}

// The pixels [x_min, x_max] x [y_min, y_max] an aligned patch must stay inside.
struct PatchRegion {
  double x_min, x_max, y_min, y_max;
};

// d model / d [u_x, u_y, a, b] at u = 0, a = b = 0, per inner pixel: the template's central-difference
// gradient, T, 1.
PatchJacobian templateJacobian(const BorderedPatch& P);

// RMS gradient [grey levels / px] along the patch's weakest direction once gain and offset are taken out:
// sqrt(smallest eigenvalue of the Schur complement of the brightness block of J^T J / 64).
double patchTexture(const BorderedPatch& P);

struct PatchTemplate {
  PatchVector T;                                 // inner pixels
  Eigen::Matrix<double, 4, kPatchPixels> step;   // H^-1 J^T (rows u_x, u_y, a, b); zero without texture
  bool textured = false;                         // patchTexture at least the threshold (H is then definite)
};
PatchTemplate prepareTemplate(const BorderedPatch& P, double min_texture);

// Bilinear samples of the 8 x 8 patch centred on u. The patch only translates, so its samples share one
// fractional offset: one block of 9 x 9 pixels and one interpolation. A patch reaching beyond the image
// (or a non-finite u) reads the nearest block inside it; the caller rejects such patches.
PatchVector translatedPatch(const GreyImageView& img, const Eigen::Vector2d& u);

// Zero-mean normalized cross-correlation; 0 when either patch is constant.
double zncc(const PatchVector& a, const PatchVector& b);

struct PatchAlignment {
  Eigen::Vector2d u = Eigen::Vector2d::Zero();  // final position
  bool converged = false;  // textured, a step below 0.03 px inside the region, and u ended inside it
  double ncc = 0.0;        // of the final patch with the template
  double gain = 1.0, offset = 0.0;  // 1 + a and b at the final position (the brightness rows of one step)
};

// Up to `iterations` Gauss-Newton steps from start; the patch's centre must stay within the region shrunk
// by half a patch.
PatchAlignment alignPatch(const GreyImageView& img, const PatchTemplate& tpl, const Eigen::Vector2d& start,
                          const PatchRegion& region, int iterations = 10);

}  // namespace previo
