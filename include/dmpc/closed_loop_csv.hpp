#pragma once
/// \file
/// \brief The CSV writer of a ClosedLoopLog in the examples' contract: header
/// `k,t,u1..um,y1..yp,x1..xn` then the log's extra columns, one row per step, 17 significant
/// digits. Kept apart from closed_loop.hpp so that the simulator needs no stream library.

#include <fstream>
#include <iomanip>
#include <ostream>
#include <stdexcept>
#include <string>

#include "dmpc/closed_loop.hpp"

namespace dmpc {

namespace detail {
/// The header line: k,t,u1..um,y1..yp,x1..xn followed by the extra column names.
template <typename Scalar>
void write_csv_header(const ClosedLoopLog<Scalar>& log, std::ostream& os) {
  os << "k,t";
  for (Index i = 1; i <= log.U.rows(); ++i) os << ",u" << i;
  for (Index i = 1; i <= log.Y.rows(); ++i) os << ",y" << i;
  for (Index i = 1; i <= log.X.rows(); ++i) os << ",x" << i;
  for (const auto& e : log.extra_names) os << "," << e;
  os << "\n";
}
/// The entries of column k of M, each after a comma, as doubles.
template <typename Scalar>
void write_csv_column(const MatrixX<Scalar>& M, Index k, std::ostream& os) {
  for (Index i = 0; i < M.rows(); ++i) os << "," << double(M(i, k));
}
}  // namespace detail

/// \brief Writes `log` to `os` in the examples' CSV contract (byte for byte as the examples'
/// writer): the header, then per step k `k,t,u[k],y[k],x[k],extra[k]` with 17 significant digits.
/// \param log the run \param os the stream (its precision is set to 17 and left so)
template <typename Scalar>
void write_csv(const ClosedLoopLog<Scalar>& log, std::ostream& os) {
  detail::write_csv_header(log, os);
  os << std::setprecision(17);
  for (Index k = 0; k < log.steps(); ++k) {
    os << static_cast<long>(k) << "," << double(log.T(k));
    detail::write_csv_column(log.U, k, os);
    detail::write_csv_column(log.Y, k, os);
    detail::write_csv_column(log.X, k, os);
    detail::write_csv_column(log.extra, k, os);
    os << "\n";
  }
}

/// \brief Writes `log` to the file `path` (see write_csv(const ClosedLoopLog&, std::ostream&)).
/// \param log the run \param path the file \throws std::runtime_error when it cannot be written
template <typename Scalar>
void write_csv(const ClosedLoopLog<Scalar>& log, const std::string& path) {
  std::ofstream file(path);
  if (!file) throw std::runtime_error("dmpc: write_csv: cannot write " + path);
  write_csv(log, file);
  if (!file) throw std::runtime_error("dmpc: write_csv: error writing " + path);
}

}  // namespace dmpc
