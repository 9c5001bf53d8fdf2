// The dense elimination kernels (graph/dense_elimination.h), compiled once for the baseline instruction
// set and, where the build supports it, a second time with -mavx2 -mfma, PREVIO_DENSE_ISA=avx2 and
// Eigen renamed (cpp/CMakeLists.txt) so that no inline function of the two builds is shared.
#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "previo/graph/dense_elimination.h"

#ifndef PREVIO_DENSE_ISA
#define PREVIO_DENSE_ISA baseline
#endif

namespace previo::dense::PREVIO_DENSE_ISA {
namespace {

using Matrix = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

bool factorFrontal(double* F, int ld, int nf) {
  Matrix Fff(F, nf, nf, Eigen::OuterStride<>(ld));
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd, 0, Eigen::OuterStride<>>> llt(Fff);
  return llt.info() == Eigen::Success;
}

void eliminateSeparator(double* F, int ld, int nf, int ns, double* b) {
  Matrix Fall(F, nf + ns, nf + ns, Eigen::OuterStride<>(ld));
  Eigen::Map<Eigen::VectorXd> bv(b, nf + ns);
  const auto L = Fall.topLeftCorner(nf, nf).triangularView<Eigen::Lower>();
  auto Fsf = Fall.bottomLeftCorner(ns, nf);
  L.transpose().solveInPlace<Eigen::OnTheRight>(Fsf);
  L.solveInPlace(bv.head(nf));
  Fall.bottomRightCorner(ns, ns).selfadjointView<Eigen::Lower>().rankUpdate(Fsf, -1.0);
  bv.tail(ns).noalias() -= Fsf * bv.head(nf);
}

}  // namespace

#define PREVIO_STR2(x) #x
#define PREVIO_STR(x) PREVIO_STR2(x)
extern const Kernels kKernels{factorFrontal, eliminateSeparator, PREVIO_STR(PREVIO_DENSE_ISA)};

}  // namespace previo::dense::PREVIO_DENSE_ISA
