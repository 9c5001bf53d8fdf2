// The dense elimination kernels (graph/dense_elimination.h): each build the CPU can run gives the Schur
// complement of a random positive definite system, and the AVX2 build agrees with the baseline one.
#include "previo/graph/dense_elimination.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstring>
#include <vector>

namespace previo {
namespace {

struct Result {
  Eigen::MatrixXd St, U;
  Eigen::VectorXd d, u;
};

// Runs the kernels on the lower triangle of A (in a buffer with a leading dimension larger than the
// matrix, as the tree's scratch memory has) and reads back S^T, d, U, u.
Result run(const dense::Kernels& k, const Eigen::MatrixXd& A, const Eigen::VectorXd& b, int nf) {
  const int n = static_cast<int>(A.rows()), ns = n - nf, ld = n + 5;
  Eigen::MatrixXd F = Eigen::MatrixXd::Constant(ld, n, 7.0);  // junk above the diagonal and below the matrix
  F.topRows(n).triangularView<Eigen::Lower>() = A;
  Eigen::VectorXd bb = b;
  EXPECT_TRUE(k.factorFrontal(F.data(), ld, nf));
  k.eliminateSeparator(F.data(), ld, nf, ns, bb.data());
  Result r;
  r.d = bb.head(nf);
  if (ns > 0) {
    r.St = F.block(nf, 0, ns, nf);
    r.U = F.block(nf, nf, ns, ns).selfadjointView<Eigen::Lower>();
    r.u = bb.tail(ns);
  }
  return r;
}

TEST(DenseElimination, EveryRunnableBuildGivesTheSchurComplement) {
  std::vector<const dense::Kernels*> builds{&dense::baselineKernels()};
  if (dense::avx2Kernels() && std::strcmp(dense::kernels().name, "avx2") == 0) builds.push_back(dense::avx2Kernels());
  for (auto [nf, ns] : {std::pair{3, 0}, {6, 40}, {15, 120}, {130, 7}}) {
    const int n = nf + ns;
    const Eigen::MatrixXd X = Eigen::MatrixXd::Random(n + 3, n);
    const Eigen::MatrixXd A = X.transpose() * X + Eigen::MatrixXd::Identity(n, n);
    const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
    // Reference: L L^T = A_ff, S = L^-1 A_fs, d = L^-1 b_f, U = A_ss - S^T S, u = b_s - S^T d.
    // (Eigen's solve of an empty right-hand side is avoided: the root clique, ns = 0, has none.)
    const Eigen::LLT<Eigen::MatrixXd> llt(A.topLeftCorner(nf, nf));
    const Eigen::VectorXd d = llt.matrixL().solve(b.head(nf));
    Eigen::MatrixXd S(nf, ns), U(ns, ns);
    Eigen::VectorXd u(ns);
    if (ns > 0) {
      S = llt.matrixL().solve(A.topRightCorner(nf, ns));
      U = A.bottomRightCorner(ns, ns) - S.transpose() * S;
      u = b.tail(ns) - S.transpose() * d;
    }
    const double tol = 1e-10 * A.cwiseAbs().maxCoeff();
    for (const dense::Kernels* k : builds) {
      SCOPED_TRACE(k->name);
      const Result r = run(*k, A, b, nf);
      EXPECT_LT((r.d - d).cwiseAbs().maxCoeff(), tol);
      if (ns > 0) {
        EXPECT_LT((r.St - S.transpose()).cwiseAbs().maxCoeff(), tol);
        EXPECT_LT((r.U - U).cwiseAbs().maxCoeff(), tol);
        EXPECT_LT((r.u - u).cwiseAbs().maxCoeff(), tol);
      }
    }
  }
}

TEST(DenseElimination, ReportsABlockThatIsNotPositiveDefinite) {
  Eigen::MatrixXd F = Eigen::MatrixXd::Identity(4, 4);
  F(2, 2) = -1.0;
  for (const dense::Kernels* k : {&dense::baselineKernels(), &dense::kernels()}) EXPECT_FALSE(k->factorFrontal(F.data(), 4, 4));
}

TEST(DenseElimination, TheCpusBuildIsChosen) {
  // On x86-64 builds with the AVX2 variant, a CPU with AVX2 and FMA runs it; elsewhere the baseline.
  const bool avx2 = dense::avx2Kernels() != nullptr && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  EXPECT_STREQ(dense::kernels().name, avx2 ? "avx2" : "baseline");
}

}  // namespace
}  // namespace previo
