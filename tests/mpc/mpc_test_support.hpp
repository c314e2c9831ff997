#pragma once
// Shared fixtures of the mpc tests: the two robot presets loaded from config/ (the tests run in
// the source root), and a dense view of the transcription's sparse derivatives.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "wheelleg/mpc/transcription.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::testing {

inline robot::RobotConfig DmBalance() { return robot::LoadRobotConfig("config/dm_balance.yaml"); }
inline robot::RobotConfig RmInfantry() { return robot::LoadRobotConfig("config/rm_infantry.yaml"); }

/// "a, b, c" of a vector, for messages.
inline std::string Row(const Eigen::VectorXd& v) {
  std::string s;
  for (int i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v(i));
  return s;
}

/// Dense m x n constraint Jacobian from the transcription's triplets (duplicates summed).
inline Eigen::MatrixXd DenseJacobian(const mpc::Transcription& t) {
  const int nnz = t.jacobian_nonzeros();
  std::vector<int> r(nnz), c(nnz);
  std::vector<double> v(nnz);
  t.JacobianStructure(r.data(), c.data());
  t.JacobianValues(v.data());
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(t.num_constraints(), t.num_variables());
  for (int i = 0; i < nnz; ++i) j(r[i], c[i]) += v[i];
  return j;
}

/// Dense symmetric n x n Lagrangian Hessian from the lower-triangle triplets.
inline Eigen::MatrixXd DenseHessian(mpc::Transcription& t, const Eigen::VectorXd& w, double sigma,
                                    const Eigen::VectorXd& lambda) {
  const int nnz = t.hessian_nonzeros();
  std::vector<int> r(nnz), c(nnz);
  std::vector<double> v(nnz);
  t.HessianStructure(r.data(), c.data());
  t.HessianValues(w.data(), sigma, lambda.data(), v.data());
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(t.num_variables(), t.num_variables());
  for (int i = 0; i < nnz; ++i) {
    h(r[i], c[i]) += v[i];
    if (r[i] != c[i]) h(c[i], r[i]) += v[i];
  }
  return h;
}

}  // namespace wheelleg::testing
