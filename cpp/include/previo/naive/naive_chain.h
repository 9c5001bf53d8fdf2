// Builds the IMU part of the naive full-rate VIN (Liu section 2) in a Problem: for samples k = 0..n-1
// between states first + k and first + k + 1, one NaiveImuFactor (eqs. 31-33) and one
// BiasRandomWalkFactor over dt_k.
#pragma once
#include <cstddef>

#include "previo/graph/problem.h"
#include "previo/naive/naive_imu_factor.h"

namespace previo {

// acc, gyro: n rows of 3 (row-major); dt: n values. Throws std::invalid_argument (naming the sample) on
// bad input or if the states first .. first + n are not in the problem; nothing is added then.
void addNaiveImuChain(Problem& problem, int first, const double* acc, const double* gyro, const double* dt,
                      std::size_t n, const ImuParams& params, double sigma_p = kDefaultNaiveSigmaP);

}  // namespace previo
