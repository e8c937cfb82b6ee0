// What Eigen's (unsupported) NumericalDiff and LevenbergMarquardt ask of a residual functor whose
// sizes are known at run time: derive from this and give inputs(), values() and operator().
#pragma once

#include <Eigen/Core>

namespace at {

struct DynamicLmFunctor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
};

}  // namespace at
