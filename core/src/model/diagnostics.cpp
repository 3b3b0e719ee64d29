#include <somato/core/model/diagnostics.h>

#include <utility>

namespace somato {

namespace {

// All problems, one per line (no trailing newline).
std::string joinProblems(const std::vector<Diagnostic>& problems) {
  if (problems.empty()) return "invalid input";
  std::string text;
  for (size_t i = 0; i < problems.size(); ++i) {
    if (i > 0) text += '\n';
    text += problems[i].str();
  }
  return text;
}

}  // namespace

// "file:line: element 'wire' name='biceps_long': unknown body 'humerous'", leaving out the
// parts that are unknown: "file: ...", "line 12: ...", "element 'body': ...", "name='x': ...".
std::string Diagnostic::str() const {
  std::string text;
  if (!file.empty()) {
    text += file;
    if (line > 0) text += ':' + std::to_string(line);
    text += ": ";
  } else if (line > 0) {
    text += "line " + std::to_string(line) + ": ";
  }
  if (!element.empty()) {
    text += "element '" + element + "'";
    if (!name.empty()) text += " name='" + name + "'";
    text += ": ";
  } else if (!name.empty()) {
    text += "name='" + name + "': ";
  }
  text += message;
  return text;
}

InputError::InputError(std::vector<Diagnostic> problems)
    : std::runtime_error(joinProblems(problems)), problems_(std::move(problems)) {}

}  // namespace somato
