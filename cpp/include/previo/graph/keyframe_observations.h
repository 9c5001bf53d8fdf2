// A keyframe's feature observations as the smoothers take them: (landmark id, undistorted normalized
// uv) pairs with an optional whitening matrix each (vision/landmark.h, Observation::W).
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "previo/graph/keyframe_state.h"

namespace previo {

// Throws std::invalid_argument, naming `who`, on a non-finite uv, a landmark observed twice, a whitening
// list of the wrong length or a whitening matrix that is not finite and invertible.
void checkKeyframeObservations(const std::string& who, const std::vector<std::pair<int, Vec2>>& obs,
                               const std::vector<Mat2>& whitening);

}  // namespace previo
