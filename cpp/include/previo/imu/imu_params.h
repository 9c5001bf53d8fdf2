// IMU noise model and gravity (docs/conventions.md): continuous-time densities in SI units as in
// Kalibr / EuRoC imu sensor.yaml; world z up, g_W = (0, 0, -gravity).
#pragma once
#include "previo/geometry/types.h"

namespace previo {

struct ImuParams {
  double gyro_noise_density;   // sigma_g   [rad/s/sqrt(Hz)]
  double accel_noise_density;  // sigma_a   [m/s^2/sqrt(Hz)]
  double gyro_random_walk;     // sigma_bg  [rad/s^2/sqrt(Hz)]
  double accel_random_walk;    // sigma_ba  [m/s^3/sqrt(Hz)]
  double gravity = 9.81;       // |g| [m/s^2]

  // Throws std::invalid_argument naming the field unless every density is finite in [0, kMaxDensity]
  // and gravity in (0, kMaxGravity]: beyond them no IMU exists and the preintegrated covariance
  // overflows. The one reader of imu sensor.yaml files is Python's (previo.datasets.read_imu_yaml).
  static constexpr double kMaxDensity = 100.0;
  static constexpr double kMaxGravity = 100.0;
  ImuParams(double gyro_noise_density, double accel_noise_density, double gyro_random_walk,
            double accel_random_walk, double gravity = 9.81);

  Vec3 gravityVector() const { return Vec3(0.0, 0.0, -gravity); }
};

}  // namespace previo
