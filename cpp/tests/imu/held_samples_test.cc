// The zero-order-hold cut of an IMU stream (imu/held_samples.h): partial first and last intervals,
// splitting an interval at a sample time changes nothing, bad intervals are rejected with the interval in the message.
#include "previo/imu/held_samples.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace previo {
namespace {

const ImuParams kParams(1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3);

TEST(HeldSamples, ClipsTheFirstAndLastIntervalsAndSplitsExactly) {
  std::vector<double> t, acc, gyro;
  for (int k = 0; k < 6; ++k) {
    t.push_back(0.01 * k);
    acc.insert(acc.end(), {0.1 * k, -0.2, 9.81});
    gyro.insert(gyro.end(), {0.3, 0.1 * k, -0.5});
  }
  PreintegratedImu whole(kParams), manual(kParams), split(kParams);
  integrateHeldSamples(&whole, t.data(), acc.data(), gyro.data(), t.size(), 0.005, 0.027);
  // Sample 0 holds over [0.005, 0.01), sample 1 over [0.01, 0.02), sample 2 over [0.02, 0.027].
  const double dts[3] = {0.005, 0.01, 0.007};
  for (int k = 0; k < 3; ++k)
    manual.integrate(Eigen::Map<const Vec3>(&acc[3 * k]), Eigen::Map<const Vec3>(&gyro[3 * k]), dts[k]);
  // Split at a sample time (within a sample the Euler step of eq. 26 is not additive).
  integrateHeldSamples(&split, t.data(), acc.data(), gyro.data(), t.size(), 0.005, 0.02);
  integrateHeldSamples(&split, t.data(), acc.data(), gyro.data(), t.size(), 0.02, 0.027);
  EXPECT_NEAR(whole.deltaT(), 0.022, 1e-15);
  for (const PreintegratedImu* q : {&manual, &split}) {
    EXPECT_LT((whole.deltaR() - q->deltaR()).norm(), 1e-14);
    EXPECT_LT((whole.deltaV() - q->deltaV()).norm(), 1e-14);
    EXPECT_LT((whole.deltaP() - q->deltaP()).norm(), 1e-14);
  }
  // An interval ending exactly on a sample time does not integrate that sample.
  PreintegratedImu on(kParams);
  integrateHeldSamples(&on, t.data(), acc.data(), gyro.data(), t.size(), 0.0, 0.02);
  EXPECT_NEAR(on.deltaT(), 0.02, 1e-15);
  EXPECT_THROW(integrateHeldSamples(&on, t.data(), acc.data(), gyro.data(), t.size(), 0.02, 0.02),
               std::invalid_argument);
  EXPECT_THROW(integrateHeldSamples(&on, t.data(), acc.data(), gyro.data(), t.size(), -0.001, 0.02),
               std::invalid_argument);
  EXPECT_THROW(integrateHeldSamples(&on, t.data(), acc.data(), gyro.data(), t.size(), 0.01, 0.051),
               std::invalid_argument);
  EXPECT_NEAR(on.deltaT(), 0.02, 1e-15);  // left unchanged
}

}  // namespace
}  // namespace previo
