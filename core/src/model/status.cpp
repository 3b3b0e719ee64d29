// Status codes and their names (see status.h).
#include <somato/core/model/status.h>

namespace somato {

const char* toString(StatusCode code) {
  switch (code) {
    case StatusCode::Ok:
      return "ok";
    case StatusCode::Infeasible:
      return "infeasible";
    case StatusCode::IterationLimit:
      return "iteration-limit";
    case StatusCode::InvalidInput:
      return "invalid-input";
    case StatusCode::NumericalFailure:
      return "numerical-failure";
    case StatusCode::Unsupported:
      return "unsupported";
    case StatusCode::InverseDynamicsFailed:
      return "inverse-dynamics-failed";
    case StatusCode::NotConverged:
      return "not-converged";
    case StatusCode::Underdetermined:
      return "underdetermined";
    case StatusCode::NoData:
      return "no-data";
    case StatusCode::IntegrationFailed:
      return "integration-failed";
  }
  return "unknown";
}

std::string Status::str() const {
  std::string s = toString(code);
  if (!message.empty()) s += ": " + message;
  return s;
}

}  // namespace somato
