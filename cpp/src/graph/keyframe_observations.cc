#include "previo/graph/keyframe_observations.h"

#include <cmath>
#include <set>
#include <stdexcept>

namespace previo {

void checkKeyframeObservations(const std::string& who, const std::vector<std::pair<int, Vec2>>& obs,
                               const std::vector<Mat2>& whitening) {
  if (!whitening.empty() && whitening.size() != obs.size())
    throw std::invalid_argument(who + ": " + std::to_string(whitening.size()) + " whitening matrices for " +
                                std::to_string(obs.size()) + " observations");
  for (const Mat2& W : whitening)
    if (!W.allFinite() || !(std::abs(W.determinant()) > 1e-12))
      throw std::invalid_argument(who + ": a whitening matrix is not finite and invertible");
  std::set<int> seen;
  for (const auto& o : obs) {
    if (!o.second.allFinite()) throw std::invalid_argument(who + ": landmark " + std::to_string(o.first) + ": non-finite uv");
    if (!seen.insert(o.first).second)
      throw std::invalid_argument(who + ": landmark " + std::to_string(o.first) + " observed twice in one keyframe");
  }
}

}  // namespace previo
