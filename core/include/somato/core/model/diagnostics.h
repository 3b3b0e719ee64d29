// somato/core/model/diagnostics.h -- problems found in input files, reported all at once.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace somato {

/// One problem: "file:line: element 'wire' name='biceps_long': unknown body 'humerous'".
struct Diagnostic {
  std::string file;     ///< may be empty (model built in code)
  int line = 0;         ///< 0 if unknown
  std::string element;  ///< XML element or column kind, e.g. "wire"; may be empty
  std::string name;     ///< element's name attribute; may be empty
  std::string message;  ///< what is wrong
  std::string str() const;
};

/// Thrown when an input is rejected; carries every problem found, what() lists them all,
/// one per line.
class InputError : public std::runtime_error {
 public:
  explicit InputError(std::vector<Diagnostic> problems);
  const std::vector<Diagnostic>& problems() const { return problems_; }

 private:
  std::vector<Diagnostic> problems_;
};

/// " (did you mean 'x'?)" for the candidate closest to `word` that is a likely typo (at most
/// two edits -- insert, delete, substitute, swap two neighbours -- and at most a third of the
/// longer word), else "". Names longer than 100 characters get no suggestion (the cost is
/// bounded: lengths * candidates).
std::string didYouMean(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace somato
