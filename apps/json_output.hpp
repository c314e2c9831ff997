#pragma once
/// @file json_output.hpp
/// Eigen matrices to JSON (arrays of rows) and to aligned text, for the CLI's two output modes.

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

namespace wheelleg::apps {

/// A matrix as an array of rows; a vector (one column) as a flat array.
nlohmann::ordered_json ToJson(const Eigen::MatrixXd& m);
/// Complex values as [[re, im], ...].
nlohmann::ordered_json ToJson(const Eigen::VectorXcd& v);
/// "name =\n  row\n  row" with fixed precision.
void PrintMatrix(std::ostream& out, const std::string& name, const Eigen::MatrixXd& m,
                 int precision = 4);
void PrintComplex(std::ostream& out, const std::string& name, const Eigen::VectorXcd& v);

}  // namespace wheelleg::apps
