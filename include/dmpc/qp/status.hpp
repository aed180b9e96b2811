#pragma once
/// \file
/// \brief Outcome of a QP solve (shared by every solver in include/dmpc/qp/).

namespace dmpc {

/// \brief Result of one call to a QP solver's `solve()`; solvers never throw at solve time.
enum class QpStatus {
  optimal,         ///< KKT conditions met to the solver's stated tolerance
  max_iterations,  ///< iteration budget exhausted; the iterate is the best available, not optimal
  infeasible,      ///< the constraints admit no point (or the equalities are linearly dependent)
  invalid_input,   ///< data passed to solve() had a wrong size or a non-finite entry
  not_run          ///< solve() has not been called yet
};

/// Lower-case name of a status ("optimal", "max_iterations", ...), for logs and test messages.
inline const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::optimal:
      return "optimal";
    case QpStatus::max_iterations:
      return "max_iterations";
    case QpStatus::infeasible:
      return "infeasible";
    case QpStatus::invalid_input:
      return "invalid_input";
    case QpStatus::not_run:
      return "not_run";
  }
  return "unknown";
}

}  // namespace dmpc
