#include "previo/imu/held_samples.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace previo {

void integrateHeldSamples(PreintegratedImu* pim, const double* t, const double* acc, const double* gyro,
                          std::size_t n, double t0, double t1) {
  if (!(t1 > t0)) throw std::invalid_argument("held IMU samples: empty interval [" + std::to_string(t0) + ", " +
                                              std::to_string(t1) + "]");
  if (n == 0 || t0 < t[0] || t1 > t[n - 1])
    throw std::invalid_argument("held IMU samples: the stream does not cover [" + std::to_string(t0) + ", " +
                                std::to_string(t1) + "]");
  // first: the sample holding at t0; last: the first sample at or after t1.
  const std::size_t first = static_cast<std::size_t>(std::upper_bound(t, t + n, t0) - t) - 1;
  const std::size_t last = static_cast<std::size_t>(std::lower_bound(t, t + n, t1) - t);
  for (std::size_t k = first; k < last; ++k) {
    const double a = k == first ? t0 : t[k], b = k + 1 == last ? t1 : t[k + 1];
    pim->integrate(Eigen::Map<const Vec3>(acc + 3 * k), Eigen::Map<const Vec3>(gyro + 3 * k), b - a);
  }
}

}  // namespace previo
