#include "io/json_matrix.hpp"

namespace ffr::io {

Json matrix_to_json(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    Json row = Json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(std::move(row));
  }
  return rows;
}

Json vector_to_json(const Eigen::VectorXd& v) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

Eigen::MatrixXd matrix_from_json(const JsonView& view, Eigen::Index rows, Eigen::Index cols) {
  const std::string shape = "an array of " + (rows >= 0 ? std::to_string(rows) : std::string("N")) +
                            " rows of " + (cols >= 0 ? std::to_string(cols) : std::string("M")) +
                            " numbers";
  if (!view.json().is_array()) view.fail(shape);
  if (rows >= 0 && static_cast<Eigen::Index>(view.size()) != rows) view.fail(shape);
  const Eigen::Index n = static_cast<Eigen::Index>(view.size());
  Eigen::Index m = cols;
  Eigen::MatrixXd out;
  for (Eigen::Index i = 0; i < n; ++i) {
    JsonView row = view.element(static_cast<std::size_t>(i));
    if (!row.json().is_array()) row.fail("a row of numbers");
    if (m < 0) m = static_cast<Eigen::Index>(row.size());
    if (static_cast<Eigen::Index>(row.size()) != m) {
      row.fail_message("row has " + std::to_string(row.size()) + " entries; expected " +
                       std::to_string(m));
    }
    if (i == 0) out.resize(n, m);
    for (Eigen::Index j = 0; j < m; ++j) {
      out(i, j) = row.element(static_cast<std::size_t>(j)).as_number(Range::any(), "");
    }
  }
  if (n == 0) out.resize(0, m < 0 ? 0 : m);
  return out;
}

Eigen::VectorXd vector_from_json(const JsonView& view, Eigen::Index size) {
  if (!view.json().is_array()) view.fail("an array of numbers");
  if (size >= 0 && static_cast<Eigen::Index>(view.size()) != size) {
    view.fail("an array of " + std::to_string(size) + " numbers");
  }
  Eigen::VectorXd out(static_cast<Eigen::Index>(view.size()));
  for (std::size_t i = 0; i < view.size(); ++i) {
    out(static_cast<Eigen::Index>(i)) = view.element(i).as_number(Range::any(), "");
  }
  return out;
}

}  // namespace ffr::io
