#include "previo/naive/naive_chain.h"

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "previo/imu/bias_factor.h"

namespace previo {

void addNaiveImuChain(Problem& problem, int first, const double* acc, const double* gyro, const double* dt,
                      std::size_t n, const ImuParams& params, double sigma_p) {
  if (first < 0 || first + static_cast<long long>(n) >= problem.numKeyframes())
    throw std::invalid_argument("addNaiveImuChain: states " + std::to_string(first) + ".." +
                                std::to_string(first + n) + " are not all in the problem (" +
                                std::to_string(problem.numKeyframes()) + " states)");
  std::vector<std::shared_ptr<KeyframeFactor>> factors;
  factors.reserve(2 * n);
  for (std::size_t k = 0; k < n; ++k) {
    const int i = first + static_cast<int>(k);
    try {
      factors.push_back(std::make_shared<NaiveImuFactor>(i, i + 1, Eigen::Map<const Vec3>(acc + 3 * k),
                                                         Eigen::Map<const Vec3>(gyro + 3 * k), dt[k], params, sigma_p));
      factors.push_back(std::make_shared<BiasRandomWalkFactor>(i, i + 1, dt[k], params));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("addNaiveImuChain: sample " + std::to_string(k) + ": " + e.what());
    }
  }
  for (auto& f : factors) problem.addFactor(f);
}

}  // namespace previo
