// The dense kernel of a clique's elimination (graph/bayes_tree.h) on raw column-major storage, so that
// it is compiled twice: for the baseline instruction set and, on x86-64, for AVX2 with FMA, which a
// clique's dense Cholesky factor and Schur complement run about 1.5x faster on. The CPU's instruction
// set picks one at run time (docs/incremental_smoothing.md, "Dense kernels"). No Eigen type crosses this
// interface: the AVX2 build puts its Eigen in a namespace of its own.
#pragma once

namespace previo::dense {

// F: column-major with leading dimension ld, holding the lower triangle of [F_ff F_fs; F_sf F_ss]
// (nf + ns square); b: the right-hand side [b_f; b_s].
struct Kernels {
  // F_ff = L L^T in place (L in the lower triangle; the strict upper triangle is not touched); false if
  // F_ff is not positive definite.
  bool (*factorFrontal)(double* F, int ld, int nf);
  // After factorFrontal: F_sf <- F_sf L^-T (= S^T), b_f <- L^-1 b_f (= d), the lower triangle of F_ss
  // <- F_ss - S^T S, b_s <- b_s - S^T d.
  void (*eliminateSeparator)(double* F, int ld, int nf, int ns, double* b);
  const char* name;
};

// The baseline kernels, and those for AVX2 with FMA if this build has them (else nullptr).
const Kernels& baselineKernels();
const Kernels* avx2Kernels();
// What the CPU runs: AVX2 if this build has it and the CPU supports AVX2 and FMA, else the baseline.
const Kernels& kernels();

}  // namespace previo::dense
