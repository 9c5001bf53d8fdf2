// Patch alignment (previo/vision/patch_alignment.h): a known sub-pixel shift with a gain and offset is
// recovered on a synthetic texture; a flat patch and a patch leaving the image are refused; the template
// Jacobian against numerical differentiation of the brightness model; the translated patch against
// per-sample bilinear interpolation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "../testing/numerical.h"
#include "previo/vision/patch_alignment.h"

namespace previo {
namespace {

// A smooth texture with gradients in every direction [grey levels]; `scale` stretches it.
double texture(double x, double y, double scale = 1.0) {
  x /= scale;
  y /= scale;
  return 128.0 + 45.0 * std::sin(0.41 * x + 0.13 * y) + 35.0 * std::cos(0.37 * y - 0.21 * x + 0.5) +
         20.0 * std::sin(0.23 * x + 0.29 * y + 1.0);
}

struct Image {
  std::vector<std::uint8_t> pixels;
  GreyImageView view;
};

// width x height pixels of gain * texture(x - shift) + offset, rounded.
Image image(int width, int height, const Eigen::Vector2d& shift, double gain, double offset) {
  Image im;
  im.pixels.resize(static_cast<std::size_t>(width) * height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      im.pixels[y * width + x] = static_cast<std::uint8_t>(
          std::lround(std::clamp(gain * texture(x - shift.x(), y - shift.y()) + offset, 0.0, 255.0)));
  im.view = {im.pixels.data(), width, height};
  return im;
}

// The bordered template of texture() centred on p.
BorderedPatch templateAt(const Eigen::Vector2d& p, double scale = 1.0) {
  BorderedPatch P;
  for (int i = 0; i < kBorderedPatch; ++i)
    for (int j = 0; j < kBorderedPatch; ++j) P(i, j) = texture(p.x() + j - 4.5, p.y() + i - 4.5, scale);
  return P;
}

const PatchRegion kWhole{0.0, 159.0, 0.0, 119.0};  // of a 160 x 120 image

TEST(PatchAlignment, RecoversASubpixelShiftWithGainAndOffset) {
  const Eigen::Vector2d shift(1.3, -0.7);
  const Image img = image(160, 120, shift, 0.8, 20.0);
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(40.0, 30.0), Eigen::Vector2d(80.5, 60.2), Eigen::Vector2d(120.0, 90.0)}) {
    const PatchTemplate tpl = prepareTemplate(templateAt(p), 4.0);
    ASSERT_TRUE(tpl.textured);
    const PatchAlignment r = alignPatch(img.view, tpl, p, kWhole);
    EXPECT_TRUE(r.converged);
    // The image is rounded to grey levels and interpolated bilinearly: a few hundredths of a pixel.
    EXPECT_LT((r.u - (p + shift)).norm(), 0.03) << r.u.transpose();
    EXPECT_GT(r.ncc, 0.999);
    // Bilinear interpolation at a fractional offset smooths the image's contrast by up to ~2 %.
    EXPECT_NEAR(r.gain, 0.8, 0.02);
    EXPECT_NEAR(r.offset, 20.0, 2.5);
  }
}

TEST(PatchAlignment, RefusesAFlatPatch) {
  const Image img = image(160, 120, Eigen::Vector2d::Zero(), 1.0, 0.0);
  BorderedPatch flat = BorderedPatch::Constant(128.0);
  EXPECT_EQ(patchTexture(flat), 0.0);
  const PatchTemplate tpl = prepareTemplate(flat, 4.0);
  EXPECT_FALSE(tpl.textured);
  const PatchAlignment r = alignPatch(img.view, tpl, Eigen::Vector2d(80.0, 60.0), kWhole);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.ncc, 0.0);  // a constant template has no correlation
  // A gradient in one direction only has no texture along the other.
  BorderedPatch ramp;
  for (int i = 0; i < kBorderedPatch; ++i)
    for (int j = 0; j < kBorderedPatch; ++j) ramp(i, j) = 10.0 * j;
  EXPECT_LT(patchTexture(ramp), 1e-3);
  EXPECT_GT(patchTexture(templateAt(Eigen::Vector2d(80.0, 60.0))), 4.0);
}

TEST(PatchAlignment, RefusesAPatchLeavingTheImage) {
  // The texture shifted so that the template's match lies 2 px from the left border: the patch's centre
  // must stay 3.5 px inside.
  const Eigen::Vector2d p(20.0, 60.0), shift(-18.0, 0.0);
  const Image img = image(160, 120, shift, 1.0, 0.0);
  const PatchTemplate tpl = prepareTemplate(templateAt(p), 4.0);
  ASSERT_TRUE(tpl.textured);
  const PatchAlignment r = alignPatch(img.view, tpl, Eigen::Vector2d(4.0, 60.0), kWhole);
  EXPECT_FALSE(r.converged);
  // Starts outside, far away or not finite: not converged, no exception; the samples of a finite start
  // are read from the nearest block inside the image.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const Eigen::Vector2d& start : {Eigen::Vector2d(-50.0, 400.0), Eigen::Vector2d(1e12, -1e12), Eigen::Vector2d(nan, 10.0)}) {
    const PatchAlignment o = alignPatch(img.view, tpl, start, kWhole);
    EXPECT_FALSE(o.converged);
    EXPECT_EQ(translatedPatch(img.view, start).allFinite(), std::isfinite(start.x()));
  }
}

TEST(PatchAlignment, TemplateJacobianIsTheModelsDerivative) {
  // Model (1 + a) T(x + u) + b of a smooth texture (3x stretched: central differences on 1 px are then
  // within ~1e-2 grey levels / px of the derivative) against numerical differentiation.
  const Eigen::Vector2d p(33.3, 47.9);
  const double scale = 3.0;
  const PatchJacobian J = templateJacobian(templateAt(p, scale));
  const PatchJacobian Jn = testing::numericalJacobian<kPatchPixels, 4>(
      [&](const Eigen::Vector4d& d) -> PatchVector {
        PatchVector m;
        for (int i = 0; i < kPatch; ++i)
          for (int j = 0; j < kPatch; ++j)
            m(i * kPatch + j) = (1.0 + d(2)) * texture(p.x() + j - 3.5 + d(0), p.y() + i - 3.5 + d(1), scale) + d(3);
        return m;
      },
      1e-5);
  EXPECT_LT((J.leftCols<2>() - Jn.leftCols<2>()).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_GT(Jn.leftCols<2>().cwiseAbs().maxCoeff(), 4.0);  // the gradients are not small
  EXPECT_LT((J.rightCols<2>() - Jn.rightCols<2>()).cwiseAbs().maxCoeff(), 1e-6);
  // The step matrix is the Gauss-Newton solve: H^-1 J^T J = I.
  const PatchTemplate tpl = prepareTemplate(templateAt(p, scale), 0.1);
  ASSERT_TRUE(tpl.textured);
  EXPECT_LT((tpl.step * J - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(PatchAlignment, TranslatedPatchIsBilinearAlsoOnTheLastRowAndColumn) {
  const Image img = image(160, 120, Eigen::Vector2d::Zero(), 1.0, 0.0);
  auto at = [&](int x, int y) { return double(img.pixels[y * 160 + x]); };
  const double h = 3.5;
  for (const Eigen::Vector2d& u : {Eigen::Vector2d(50.3, 70.8), Eigen::Vector2d(159 - h, 119 - h), Eigen::Vector2d(h, h),
                                  Eigen::Vector2d(159 - h, 50.25), Eigen::Vector2d(80.5, 119 - h)}) {
    const PatchVector v = translatedPatch(img.view, u);
    for (int i = 0; i < kPatch; ++i)
      for (int j = 0; j < kPatch; ++j) {
        const double x = u.x() + j - h, y = u.y() + i - h;
        const int x0 = std::min(int(std::floor(x)), 158), y0 = std::min(int(std::floor(y)), 118);
        const double fx = x - x0, fy = y - y0;
        const double ref = (at(x0, y0) * (1 - fx) + at(x0 + 1, y0) * fx) * (1 - fy) +
                           (at(x0, y0 + 1) * (1 - fx) + at(x0 + 1, y0 + 1) * fx) * fy;
        EXPECT_NEAR(v(i * kPatch + j), ref, 1e-9);
      }
  }
}

}  // namespace
}  // namespace previo
