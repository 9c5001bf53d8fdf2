// Preintegrates one second of a constant-rate turn at 200 Hz and predicts the state from rest.
#include <cmath>
#include <cstdio>

#include "previo/imu/preintegrated_imu.h"

int main() {
  const previo::ImuParams params(1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3);  // EuRoC ADIS16448
  previo::PreintegratedImu pim(params);
  const previo::Vec3 gyro(0.0, 0.0, 0.5), acc(0.0, 0.0, params.gravity);  // hovering, yawing
  for (int k = 0; k < 200; ++k) pim.integrate(acc, gyro, 0.005);
  const previo::NavState xj = pim.predict(previo::NavState(), previo::Vec3::Zero(), previo::Vec3::Zero());
  const double yaw = previo::logSO3(xj.R).z();
  std::printf("dt=%.3f s  yaw=%.6f rad  p=(%.2e, %.2e, %.2e)  sigma_yaw=%.3e rad\n", pim.deltaT(), yaw,
              xj.p.x(), xj.p.y(), xj.p.z(), std::sqrt(pim.covariance()(2, 2)));
  return (std::abs(yaw - 0.5) < 1e-12 && xj.p.norm() < 1e-12) ? 0 : 1;
}
