#include "cli.h"

#include <somato/core/io/table.h>

#include <algorithm>
#include <filesystem>

namespace somato::cli {

Args::Args(int argc, char** argv, int first, const std::vector<std::string>& options,
           const std::vector<std::string>& flags) {
  auto contains = [](const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  for (int i = first; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) != 0) {
      positional_.push_back(a);
      continue;
    }
    if (contains(flags, a)) {
      values_[a] = "1";
    } else if (contains(options, a)) {
      if (i + 1 >= argc) throw UsageError("option " + a + " needs a value");
      values_[a] = argv[++i];
    } else {
      throw UsageError("unknown option " + a);
    }
  }
}

const std::string& Args::required(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw UsageError("missing required option " + name);
  return it->second;
}

std::string Args::get(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

double Args::number(const std::string& name, double fallback) const {
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  double v;
  if (!parseDouble(it->second, v) || !std::isfinite(v))
    throw UsageError("option " + name + ": '" + it->second + "' is not a finite number");
  return v;
}

int Args::integer(const std::string& name, int fallback) const {
  const double v = number(name, fallback);
  if (v != static_cast<int>(v)) throw UsageError("option " + name + " must be an integer");
  return static_cast<int>(v);
}

int Args::digits() const {
  const int d = integer("--digits", 17);
  if (d < 1 || d > 17) throw UsageError("--digits must be in 1..17");
  return d;
}

void makeDirectory(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec || !std::filesystem::is_directory(path))
    throw std::runtime_error("cannot create output directory '" + path + "': " + ec.message());
}

}  // namespace somato::cli
