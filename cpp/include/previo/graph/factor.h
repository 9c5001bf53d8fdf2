// Factors on keyframe variables (IMU, bias random walk, priors, marginalization priors). Each returns
// its whitened residual and one whitened Jacobian per key, 15 columns in the keyframe tangent order;
// rows are dynamic up to MaxRows so that no factor allocates on the heap. Vision factors are not of this
// kind: they live with their landmark in the problem (graph/problem.h), which eliminates the landmark.
#pragma once
#include <memory>
#include <vector>

#include "previo/graph/keyframe_state.h"

namespace previo {

constexpr int kFactorMaxRows = 15;
// Keys per factor at most: the solver and the cost hold a factor's states and Jacobians in arrays of this
// size; Problem::addFactor rejects a factor with more keys.
constexpr int kFactorMaxKeys = 8;
using FactorResidual = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kFactorMaxRows, 1>;
using FactorJacobian = Eigen::Matrix<double, Eigen::Dynamic, 15, 0, kFactorMaxRows, 15>;

class KeyframeFactor {
 public:
  virtual ~KeyframeFactor() = default;
  // Keyframe indices the factor touches (into the problem's keyframe list).
  const std::vector<int>& keys() const { return keys_; }
  virtual int dim() const = 0;
  // Whitened residual r and Jacobians J[k] = d r / d x_keys[k] (right perturbation, 15 columns).
  // `states` holds one pointer per key, in key order.
  virtual void linearize(const KeyframeState* const* states, FactorResidual* r,
                         FactorJacobian* J) const = 0;
  // Whitened residual only.
  virtual FactorResidual residual(const KeyframeState* const* states) const = 0;
  // A copy with the keys renumbered (used by the fixed-lag window).
  virtual std::shared_ptr<KeyframeFactor> cloneWithKeys(const std::vector<int>& keys) const = 0;

 protected:
  explicit KeyframeFactor(std::vector<int> keys) : keys_(std::move(keys)) {}
  std::vector<int> keys_;
};

}  // namespace previo
