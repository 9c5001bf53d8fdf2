// IMU noise model and gravity (DESIGN.md conventions): continuous-time densities in SI units as in
// Kalibr / EuRoC imu sensor.yaml; world z up, g_W = (0, 0, -gravity).
#pragma once
#include <string>

#include "previo/geometry/types.h"

namespace previo {

struct ImuParams {
  double gyro_noise_density;   // sigma_g   [rad/s/sqrt(Hz)]
  double accel_noise_density;  // sigma_a   [m/s^2/sqrt(Hz)]
  double gyro_random_walk;     // sigma_bg  [rad/s^2/sqrt(Hz)]
  double accel_random_walk;    // sigma_ba  [m/s^3/sqrt(Hz)]
  double gravity = 9.81;       // |g| [m/s^2]

  // Throws std::invalid_argument naming the field if a value is negative, NaN or inf
  // (or gravity <= 0).
  ImuParams(double gyro_noise_density, double accel_noise_density, double gyro_random_walk,
            double accel_random_walk, double gravity = 9.81);

  Vec3 gravityVector() const { return Vec3(0.0, 0.0, -gravity); }

  // Reads the four noise keys of a Kalibr / EuRoC imu sensor.yaml (and `gravity` or
  // `gravity_magnitude` if present). Errors name the file, line and key.
  static ImuParams fromYaml(const std::string& path);
};

}  // namespace previo
