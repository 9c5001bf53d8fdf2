// Cutting an IMU stream to an interval under the zero-order hold of docs/conventions.md: sample k (at
// t[k]) holds over [t[k], t[k+1]); the partial first and last intervals are clipped to the interval.
// The C++ home of the rule of previo.imu.held_samples (which works on int64 ns; here seconds).
#pragma once
#include <cstddef>

#include "previo/imu/preintegrated_imu.h"

namespace previo {

// Integrates the samples covering [t0, t1] into *pim: t (n, strictly increasing), acc and gyro (n x 3,
// row-major). Throws std::invalid_argument if t1 <= t0 or the samples do not cover [t0, t1].
void integrateHeldSamples(PreintegratedImu* pim, const double* t, const double* acc, const double* gyro,
                          std::size_t n, double t0, double t1);

}  // namespace previo
