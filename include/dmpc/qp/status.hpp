#pragma once
/// \file
/// \brief Outcome of a QP solve (shared by every solver in include/dmpc/qp/).

namespace dmpc {

/// \brief Result of one call to a QP solver's `solve()`; solvers never throw at solve time.
enum class QpStatus {
  optimal,         ///< KKT conditions met (verified) to the solver's stated tolerance
  max_iterations,  ///< iteration budget exhausted; the iterate is the best available, not optimal
  infeasible,      ///< the constraints admit no point (the exact solver holds a certificate)
  invalid_input,   ///< data passed to solve() had a wrong size or a non-finite entry
  not_run,         ///< solve() has not been called yet
  inaccurate       ///< the solver stopped at a point it could not verify (rounding on extremely
                   ///< ill-conditioned or overflowing data); neither optimal nor infeasible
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
    case QpStatus::inaccurate:
      return "inaccurate";
  }
  return "unknown";
}

}  // namespace dmpc
