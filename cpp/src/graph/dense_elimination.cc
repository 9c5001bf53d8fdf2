#include "previo/graph/dense_elimination.h"

namespace previo::dense {

namespace baseline {
extern const Kernels kKernels;
}
#ifdef PREVIO_DENSE_AVX2
namespace avx2 {
extern const Kernels kKernels;
}
#endif

const Kernels& baselineKernels() { return baseline::kKernels; }

const Kernels* avx2Kernels() {
#ifdef PREVIO_DENSE_AVX2
  return &avx2::kKernels;
#else
  return nullptr;
#endif
}

const Kernels& kernels() {
  static const Kernels* const chosen = [] {
#ifdef PREVIO_DENSE_AVX2
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return avx2Kernels();
#endif
    return &baselineKernels();
  }();
  return *chosen;
}

}  // namespace previo::dense
