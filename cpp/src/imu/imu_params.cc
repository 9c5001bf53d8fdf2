#include "previo/imu/imu_params.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace previo {

namespace {
void checkDensity(const char* name, double value) {
  if (!(value >= 0.0 && value <= ImuParams::kMaxDensity))  // NaN fails both
    throw std::invalid_argument(std::string("ImuParams: ") + name + " must be in [0, 100], got " +
                                std::to_string(value));
}
}  // namespace

ImuParams::ImuParams(double gyro_noise_density_, double accel_noise_density_, double gyro_random_walk_,
                     double accel_random_walk_, double gravity_)
    : gyro_noise_density(gyro_noise_density_),
      accel_noise_density(accel_noise_density_),
      gyro_random_walk(gyro_random_walk_),
      accel_random_walk(accel_random_walk_),
      gravity(gravity_) {
  checkDensity("gyro_noise_density", gyro_noise_density);
  checkDensity("accel_noise_density", accel_noise_density);
  checkDensity("gyro_random_walk", gyro_random_walk);
  checkDensity("accel_random_walk", accel_random_walk);
  if (!(gravity > 0.0 && gravity <= kMaxGravity))
    throw std::invalid_argument("ImuParams: gravity must be in (0, 100], got " + std::to_string(gravity));
}
}  // namespace previo
