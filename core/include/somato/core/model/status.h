// somato/core/model/status.h -- the outcome of a solve or a stage: one code and one message,
// the same type for every solver (force distribution, inverse kinematics, virtual-link
// balance, statics, simulation) and for the frames of an analysis.
#pragma once

#include <string>

namespace somato {

/// What happened. The integer values are stable: they are the `status` columns of the
/// output tables (metrics.sto of `somato distribute`, the IK summary). Codes from Ok to
/// Unsupported are those of the force distribution; the others name the stage that failed.
enum class StatusCode {
  Ok = 0,                     ///< the stage produced its results
  Infeasible = 1,             ///< no admissible solution (exact force distribution)
  IterationLimit = 2,         ///< iteration or time limit reached; results = last iterate
  InvalidInput = 3,           ///< NaN/Inf or a wrong size in the inputs; results NaN
  NumericalFailure = 4,       ///< the solver failed (the message says how)
  Unsupported = 5,            ///< formulation/solver pair not implemented
  InverseDynamicsFailed = 6,  ///< a frame's inverse dynamics threw: no tau_G, no tensions
  NotConverged = 7,        ///< an iterative solve stopped above its tolerance (message: residual)
  Underdetermined = 8,     ///< solved, but the data do not determine every unknown (warning)
  NoData = 9,              ///< nothing to solve with (e.g. no usable marker in a frame)
  IntegrationFailed = 10,  ///< the time integration stopped (message: time and element)
};
/// "ok", "infeasible", "iteration-limit", "invalid-input", "numerical-failure",
/// "unsupported", "inverse-dynamics-failed", "not-converged", "underdetermined", "no-data",
/// "integration-failed".
const char* toString(StatusCode code);

/// The outcome of one solve. Good when the code is Ok and there is no message; a result may
/// keep the code Ok and still carry a message (a warning: e.g. a frame's tensions exist but
/// its virtual links did not balance).
struct Status {
  StatusCode code = StatusCode::Ok;
  std::string message;  ///< empty, or what went wrong, naming the frame / element / time

  bool ok() const { return code == StatusCode::Ok && message.empty(); }
  /// "<code>" or "<code>: <message>".
  std::string str() const;
};

}  // namespace somato
