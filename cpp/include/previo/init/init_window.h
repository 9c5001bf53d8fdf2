// The measurements of Martinelli's closed form (IROS 2013, section IV), expressed in the body (IMU)
// frame at the first camera time t_1 = T_in = 0: for each camera frame j the rotation C_{T_in}^{t_j}
// (Delta R_1j of the gyro preintegration), S_j of eq. (9) (= Delta p_1j, the accelerometer double
// integral) with their bias Jacobians, and the unit bearings of the N_f features in the camera frame.
#pragma once
#include <vector>

#include <Eigen/Core>

#include "previo/geometry/camera_extrinsics.h"
#include "previo/geometry/types.h"
#include "previo/imu/imu_params.h"

namespace previo {

struct InitFrame {
  double t = 0.0;                  // seconds since the first frame
  Mat3 R = Mat3::Identity();       // C_{T_in}^{t_j}: body at t_j -> body at t_1
  Vec3 S = Vec3::Zero();           // S_j of eq. (9) at the bias linearization point
  Mat3 dR_dbg = Mat3::Zero();      // preintegration bias Jacobians (zero for the first frame)
  Mat3 dS_dba = Mat3::Zero();
  Mat3 dS_dbg = Mat3::Zero();
  std::vector<Vec3> bearings;      // N_f unit vectors in the camera frame, same feature order in every frame
};

struct InitWindow {
  std::vector<InitFrame> frames;
  Vec3 bias_acc = Vec3::Zero();    // linearization point of the preintegration
  Vec3 bias_gyro = Vec3::Zero();
  int numFrames() const { return static_cast<int>(frames.size()); }
  int numFeatures() const { return frames.empty() ? 0 : static_cast<int>(frames.front().bearings.size()); }
};

using RowMatX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Builds the window from raw IMU samples (zero-order hold, docs/conventions.md) and camera times:
// imu_t (N), acc, gyro (N x 3), frame_t (n_i), bearings (n_i * N_f x 3, frame-major: row j * N_f + i).
// Times in seconds on any common origin. Throws std::invalid_argument naming the failed condition.
InitWindow preintegrateWindow(const ImuParams& params, const Eigen::VectorXd& imu_t, const RowMatX3& acc,
                              const RowMatX3& gyro, const Eigen::VectorXd& frame_t, const RowMatX3& bearings,
                              const Vec3& bias_acc = Vec3::Zero(), const Vec3& bias_gyro = Vec3::Zero());

// Structural checks shared by every consumer: >= 1 frame, >= 1 feature, equal feature counts, finite
// values, t_1 = 0 and increasing times, nonzero bearings (they are normalized by the consumers).
// Throws std::invalid_argument naming frame, feature and field.
void validateWindow(const InitWindow& window);

}  // namespace previo
