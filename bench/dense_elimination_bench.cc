// Microseconds per clique elimination (graph/dense_elimination.h: the in-place Cholesky factor of the
// frontal block, S^T, d, and the rank update of U), the baseline build against the AVX2 + FMA build, on
// clique shapes of the incremental smoother's benchmarks (frontal + separator dimensions). Thread CPU
// time; the two builds alternate per repeat, and the ratio is the median of the per-repeat ratios.
// Run: build/<dir>/dense_elimination_bench [repeats]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <utility>
#include <vector>

#include "previo/graph/dense_elimination.h"

namespace {

double cpuNow() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// A positive definite (nf + ns)^2 system, column-major.
std::vector<double> system(int n, std::mt19937* rng) {
  std::normal_distribution<double> g;
  std::vector<double> X(static_cast<std::size_t>(n + 2) * n), A(static_cast<std::size_t>(n) * n, 0.0);
  for (double& x : X) x = g(*rng);
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) {
      double s = i == j ? 1.0 : 0.0;
      for (int k = 0; k < n + 2; ++k) s += X[k + (n + 2) * i] * X[k + (n + 2) * j];
      A[i + n * j] = s;
    }
  return A;
}

double time(const previo::dense::Kernels& k, const std::vector<double>& A, int nf, int ns, int reps) {
  const int n = nf + ns;
  std::vector<double> F(A.size()), b(n, 1.0);
  const double t0 = cpuNow();
  for (int r = 0; r < reps; ++r) {
    std::copy(A.begin(), A.end(), F.begin());
    std::fill(b.begin(), b.end(), 1.0);
    if (!k.factorFrontal(F.data(), n, nf)) std::abort();
    k.eliminateSeparator(F.data(), n, nf, ns, b.data());
  }
  return (cpuNow() - t0) / reps * 1e6;
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 7;
  const previo::dense::Kernels* avx2 = previo::dense::avx2Kernels();
  if (!avx2 || &previo::dense::kernels() != avx2) {
    std::printf("this build or CPU has no AVX2 + FMA kernels: the baseline runs (%s)\n", previo::dense::kernels().name);
    return 0;
  }
  std::mt19937 rng(1);
  std::printf("%-22s %12s %12s %8s\n", "clique (frontal+sep)", "baseline us", "avx2 us", "ratio");
  const std::pair<int, int> shapes[] = {{3, 40}, {6, 114}, {9, 60}, {15, 120}, {125, 0}, {36, 573}, {369, 0}};
  for (auto [nf, ns] : shapes) {
    const std::vector<double> A = system(nf + ns, &rng);
    const int reps = std::max(3, static_cast<int>(2e8 / ((nf + ns) * double(nf + ns) * (nf + ns) / 3 + 1e5)));
    std::vector<double> tb, ta, ratio;
    for (int r = 0; r < repeats; ++r) {
      tb.push_back(time(previo::dense::baselineKernels(), A, nf, ns, reps));
      ta.push_back(time(*avx2, A, nf, ns, reps));
      ratio.push_back(tb.back() / ta.back());
    }
    std::printf("%3d + %-16d %12.2f %12.2f %7.2fx\n", nf, ns, median(tb), median(ta), median(ratio));
  }
  return 0;
}
