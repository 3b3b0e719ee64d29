#include <somato/core/model/diagnostics.h>

#include <algorithm>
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

// Edits (insert, delete, substitute, swap two neighbours) that turn a into b.
size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::vector<size_t>> d(a.size() + 1, std::vector<size_t>(b.size() + 1));
  for (size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (size_t i = 1; i <= a.size(); ++i)
    for (size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min(
          {d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

}  // namespace

std::string didYouMean(const std::string& word, const std::vector<std::string>& candidates) {
  constexpr size_t kLongest = 100;  // longer names: no suggestion (bounded cost)
  if (word.size() > kLongest) return std::string();
  const std::string* best = nullptr;
  size_t best_distance = 3;
  for (const std::string& candidate : candidates) {
    // Two edits change the length by at most two: skip the others without the table.
    if (candidate.size() > kLongest || candidate.size() + 2 < word.size() ||
        word.size() + 2 < candidate.size())
      continue;
    const size_t d = editDistance(word, candidate);
    if (d < best_distance && 3 * d <= std::max(word.size(), candidate.size())) {
      best_distance = d;
      best = &candidate;
    }
  }
  return best ? " (did you mean '" + *best + "'?)" : std::string();
}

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
