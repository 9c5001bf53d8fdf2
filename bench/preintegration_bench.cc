// ns per sample of PreintegratedImu::integrate (full covariance + bias Jacobians), pure C++.
// Prints one line per repeat and the median; bench/bench_preintegration.py runs it beside gtsam.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "previo/imu/preintegrated_imu.h"

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 200;          // samples per preintegration
  const int reps = argc > 2 ? std::atoi(argv[2]) : 5000;      // preintegrations per repeat
  std::mt19937 rng(1);
  std::normal_distribution<double> g;
  std::vector<previo::Vec3> acc(n), gyro(n);
  for (int k = 0; k < n; ++k) {
    acc[k] = previo::Vec3(g(rng), g(rng), 9.81 + g(rng));
    gyro[k] = previo::Vec3(g(rng), g(rng), g(rng));
  }
  const previo::ImuParams params(1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3);
  previo::PreintegratedImu pim(params);
  // CPU time of this thread (robust on a shared machine) and wall time.
  auto cpu_now = [] {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e9 + ts.tv_nsec;
  };
  std::vector<double> ns, wall;
  double sink = 0.0;
  for (int r = 0; r < 9; ++r) {
    const double c0 = cpu_now();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < reps; ++i) {
      pim.reset(previo::Vec3::Zero(), previo::Vec3::Zero());
      for (int k = 0; k < n; ++k) pim.integrate(acc[k], gyro[k], 0.005);
      sink += pim.covariance()(0, 0);
    }
    const auto t1 = std::chrono::steady_clock::now();
    ns.push_back((cpu_now() - c0) / (double(n) * reps));
    wall.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / (double(n) * reps));
  }
  std::sort(ns.begin(), ns.end());
  std::sort(wall.begin(), wall.end());
  std::printf("previo C++ integrate: median %.1f ns/sample CPU (min %.1f, max %.1f), wall median %.1f, "
              "9 repeats of %d x %d samples%s\n",
              ns[4], ns[0], ns[8], wall[4], reps, n, sink == 0.0 ? "!" : "");
  return 0;
}
