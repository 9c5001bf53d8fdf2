#include "previo/init/init_window.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "previo/imu/held_samples.h"

namespace previo {

namespace {
[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument("closed-form init: " + what); }

bool finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

std::string frameName(int j) { return "frame " + std::to_string(j); }
}  // namespace

void validateWindow(const InitWindow& w) {
  if (w.frames.empty()) fail("no frames (need n_i >= 1)");
  const int nf = w.numFeatures();
  if (nf < 1) fail("no features in frame 0 (need N_f >= 1)");
  if (!w.bias_acc.allFinite() || !w.bias_gyro.allFinite()) fail("non-finite bias linearization point");
  for (int j = 0; j < w.numFrames(); ++j) {
    const InitFrame& f = w.frames[j];
    if (static_cast<int>(f.bearings.size()) != nf)
      fail(frameName(j) + " has " + std::to_string(f.bearings.size()) + " bearings, frame 0 has " +
           std::to_string(nf) + " (every frame must observe the same N_f features)");
    if (!std::isfinite(f.t)) fail(frameName(j) + ": non-finite time");
    if (!finite(f.R) || !finite(f.S) || !finite(f.dR_dbg) || !finite(f.dS_dba) || !finite(f.dS_dbg))
      fail(frameName(j) + ": non-finite rotation, S or bias Jacobian");
    if (j > 0 && !(f.t > w.frames[j - 1].t))
      fail(frameName(j) + ": time " + std::to_string(f.t) + " not after the previous frame's " +
           std::to_string(w.frames[j - 1].t));
    for (int i = 0; i < nf; ++i) {
      const Vec3& b = f.bearings[i];
      if (!b.allFinite()) fail(frameName(j) + " feature " + std::to_string(i) + ": non-finite bearing");
      if (!(b.norm() > 1e-12)) fail(frameName(j) + " feature " + std::to_string(i) + ": zero bearing");
    }
  }
  const InitFrame& f0 = w.frames.front();
  if (f0.t != 0.0) fail("frame 0 must be at t = 0 (the window is expressed relative to T_in)");
  if ((f0.R - Mat3::Identity()).norm() > 1e-12 || f0.S.norm() > 1e-12)
    fail("frame 0 must have R = I and S = 0 (it is the reference frame)");
}

InitWindow preintegrateWindow(const ImuParams& params, const Eigen::VectorXd& imu_t, const RowMatX3& acc,
                              const RowMatX3& gyro, const Eigen::VectorXd& frame_t, const RowMatX3& bearings,
                              const Vec3& bias_acc, const Vec3& bias_gyro) {
  const Eigen::Index n = imu_t.size(), ni = frame_t.size();
  if (acc.rows() != n || gyro.rows() != n)
    fail("imu_t, acc and gyro must have the same number of rows (" + std::to_string(n) + ", " +
         std::to_string(acc.rows()) + ", " + std::to_string(gyro.rows()) + ")");
  if (n < 2) fail("need at least 2 IMU samples, got " + std::to_string(n));
  if (ni < 1) fail("no frame times");
  if (bearings.rows() % ni != 0 || bearings.rows() == 0)
    fail("bearings has " + std::to_string(bearings.rows()) + " rows, not a positive multiple of the " +
         std::to_string(ni) + " frames");
  if (!imu_t.allFinite() || !frame_t.allFinite()) fail("non-finite time stamp");
  for (Eigen::Index k = 1; k < n; ++k)
    if (!(imu_t[k] > imu_t[k - 1])) fail("IMU time stamps not increasing at sample " + std::to_string(k));
  for (Eigen::Index j = 1; j < ni; ++j)
    if (!(frame_t[j] > frame_t[j - 1])) fail("frame times not increasing at frame " + std::to_string(j));
  if (frame_t[0] < imu_t[0] || frame_t[ni - 1] > imu_t[n - 1])
    fail("frame times [" + std::to_string(frame_t[0]) + ", " + std::to_string(frame_t[ni - 1]) +
         "] not covered by the IMU samples [" + std::to_string(imu_t[0]) + ", " + std::to_string(imu_t[n - 1]) + "]");
  const int nf = static_cast<int>(bearings.rows() / ni);

  InitWindow w;
  w.bias_acc = bias_acc;
  w.bias_gyro = bias_gyro;
  PreintegratedImu pim(params, bias_acc, bias_gyro);
  for (Eigen::Index j = 0; j < ni; ++j) {
    if (j > 0) integrateHeldSamples(&pim, imu_t.data(), acc.data(), gyro.data(), static_cast<std::size_t>(n), frame_t[j - 1],
                                    frame_t[j]);
    InitFrame f;
    f.t = frame_t[j] - frame_t[0];
    if (j > 0) {
      f.R = pim.deltaR();
      f.S = pim.deltaP();
      f.dR_dbg = pim.dR_dbg();
      f.dS_dba = pim.dp_dba();
      f.dS_dbg = pim.dp_dbg();
    }
    for (int i = 0; i < nf; ++i) f.bearings.push_back(bearings.row(j * nf + i).transpose());
    w.frames.push_back(std::move(f));
  }
  validateWindow(w);
  return w;
}

}  // namespace previo
