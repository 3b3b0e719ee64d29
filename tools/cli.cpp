#include "cli.h"

#include <somato/core/io/osim_import.h>
#include <somato/core/io/table.h>
#include <somato/core/model/diagnostics.h>
#include <somato/core/model/model_xml.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <set>
#include <sstream>

namespace somato::cli {

namespace {
CommandInfo& current() {
  static CommandInfo info;
  return info;
}
}  // namespace

const CommandInfo& currentCommand() { return current(); }

void setCurrentCommand(const std::string& name, const std::string& usage) {
  current() = CommandInfo{name, usage};
}

std::string usageErrorText(const CommandInfo& command, const std::string& what) {
  const std::string name = command.name.empty() ? "" : " " + command.name;
  std::string text = "somato" + name + ": " + what + "\n";
  // The synopsis: the first line and the continuation lines (indented by three spaces or
  // more) after it; the description that follows is left to --help.
  std::istringstream lines(command.usage);
  std::string line;
  for (bool first = true; std::getline(lines, line); first = false) {
    if (!first && line.rfind("   ", 0) != 0) break;
    text += line + '\n';
  }
  return text + "Run 'somato" + name + " --help' for " +
         (command.name.empty() ? "the commands" : "all its options") + ".\n";
}

Args::Args(int argc, char** argv, int first, const std::vector<std::string>& options,
           const std::vector<std::string>& flags, const std::string& usage) {
  auto contains = [](const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  std::string name;
  for (int i = 1; i < first && i < argc; ++i) name += (i > 1 ? " " : "") + std::string(argv[i]);
  setCurrentCommand(name, usage);
  if (!usage.empty()) {
    // --help wins over every other mistake on the line (but not as the value of an option).
    for (int i = first; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--help" || a == "-h") throw HelpRequest{usage};
      if (contains(options, a)) ++i;
    }
  }
  for (int i = first; i < argc; ++i) {
    const std::string a =
        argv[i] == std::string("-h") && contains(flags, "--help") ? "--help" : argv[i];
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
      std::vector<std::string> known = options;
      known.insert(known.end(), flags.begin(), flags.end());
      throw UsageError("unknown option " + a + didYouMean(a, known));
    }
  }
}

const std::string& Args::required(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw UsageError("missing required option " + name);
  return it->second;
}

const std::string& Args::onePositional(const std::string& what) const {
  if (positional_.size() != 1)
    throw UsageError("expected one " + what + ", got " + std::to_string(positional_.size()) +
                     (positional_.empty() ? "" : " ('" + positional_[0] + "', ...)"));
  return positional_[0];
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

Model loadModelFile(const std::string& path) {
  if (!isOsimPath(path)) return loadModel(path);
  OsimImport imported = importOsim(path);
  static std::set<std::string> reported;
  if (reported.insert(path).second)
    std::cerr << path << ": imported " << formatOsimReport(imported);
  return std::move(imported.model);
}

}  // namespace somato::cli
