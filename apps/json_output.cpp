#include "json_output.hpp"

#include <iomanip>

namespace wheelleg::apps {

nlohmann::ordered_json ToJson(const Eigen::MatrixXd& m) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    j.push_back(row);
  }
  return j;
}

nlohmann::ordered_json ToJson(const Eigen::VectorXcd& v) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) j.push_back({v[i].real(), v[i].imag()});
  return j;
}

void PrintMatrix(std::ostream& out, const std::string& name, const Eigen::MatrixXd& m,
                 int precision) {
  out << name << " =\n";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    out << "  ";
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      out << std::setw(precision + 8) << std::fixed << std::setprecision(precision) << m(r, c);
    }
    out << "\n";
  }
  out.unsetf(std::ios::fixed);
}

void PrintComplex(std::ostream& out, const std::string& name, const Eigen::VectorXcd& v) {
  out << name << " =\n";
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    out << "  " << std::setw(12) << std::fixed << std::setprecision(4) << v[i].real()
        << (v[i].imag() < 0 ? " - " : " + ") << std::setprecision(4) << std::abs(v[i].imag())
        << "i\n";
  }
  out.unsetf(std::ios::fixed);
}

}  // namespace wheelleg::apps
