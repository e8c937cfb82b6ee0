// The pose prior of the paper's eq. 12 (after SMPLify): a Gaussian mixture over the body
// joints' rotations (joints 1..23 of smpl-24, axis-angle, 69 numbers), learned from motion
// capture fitted with the same solver. The fit adds -log of the best component as a residual.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "body/body_model.h"

namespace at {

struct PosePrior {
  static constexpr int kDims = 3 * (kBodyJoints - 1);
  std::vector<double> weights;
  std::vector<Eigen::VectorXd> means;
  std::vector<Eigen::MatrixXd> precisionRoots;  // L with L L^T = inverse covariance
  std::vector<double> penalties;                // -log(weight) - log det(L): picks the best component

  bool empty() const { return weights.empty(); }
  // theta of joints 1..23 (69 values) -> index of the component with the lowest cost.
  int bestComponent(const Eigen::VectorXd& body) const;
  // Residual L^T (theta - mu) of that component (its squared norm / 2 is eq. 12 up to constants).
  Eigen::VectorXd residual(const Eigen::VectorXd& body, int component) const;
};

// Learns a K-component full-covariance mixture (OpenCV EM) from samples (one 69-vector per row).
PosePrior learnPosePrior(const Eigen::MatrixXd& samples, int components = 8);
void savePosePrior(const PosePrior& p, const std::string& path);
// Throws InputError naming the file.
PosePrior loadPosePrior(const std::string& path);

}  // namespace at
