// Command-line helpers shared by the somato subcommands.
#pragma once

#include <somato/core/model/model.h>

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace somato::cli {

/// A usage error (exit status 2): unknown option, missing value, missing required option.
/// main() prints the message with the usage of the subcommand that was running (see
/// currentCommand()), not the top-level usage.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// `--help` or `-h` given to a subcommand that declared its usage: main() prints `usage` to
/// stdout and exits with status 0.
struct HelpRequest {
  std::string usage;
};

/// The subcommand being run: its name as typed ("model info") and its usage text (empty if the
/// subcommand did not declare one). The synopsis is the usage's first line with the lines
/// indented by three spaces or more that follow it; the description after it is for --help.
struct CommandInfo {
  std::string name;
  std::string usage;
};

/// The subcommand whose Args were parsed last (or named with setCurrentCommand()).
const CommandInfo& currentCommand();

/// Declares the subcommand being run, for usage errors thrown before its Args are parsed.
void setCurrentCommand(const std::string& name, const std::string& usage);

/// The message main() prints for a usage error `what` of `command`: "somato NAME: WHAT", the
/// synopsis of the command's usage and a pointer to 'somato NAME --help'.
std::string usageErrorText(const CommandInfo& command, const std::string& what);

/// Options of one subcommand: "--name value" pairs and "--flag"s; positional arguments.
class Args {
 public:
  /// Parses argv[first..]; `flags` take no value, `options` take one. The subcommand's name is
  /// argv[1..first) and it becomes currentCommand(). With a `usage`, `--help`/`-h` anywhere
  /// throws HelpRequest{usage}. Throws UsageError on an unknown option (with "did you mean")
  /// or an option without its value.
  Args(int argc, char** argv, int first, const std::vector<std::string>& options,
       const std::vector<std::string>& flags = {}, const std::string& usage = {});
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  /// The value of a required option (UsageError if absent).
  const std::string& required(const std::string& name) const;
  std::string get(const std::string& name, const std::string& fallback) const;
  double number(const std::string& name, double fallback) const;
  int integer(const std::string& name, int fallback) const;
  /// --digits: significant digits of numbers in output files, 1..17 (default 17, lossless).
  int digits() const;
  const std::vector<std::string>& positional() const { return positional_; }
  /// The only positional argument, `what` it is ("model file"); UsageError unless exactly one.
  const std::string& onePositional(const std::string& what) const;

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

/// Creates a directory (and parents); throws std::runtime_error naming it on failure.
void makeDirectory(const std::string& path);

/// The model file of a subcommand: a somato model (model_xml.h: loadModel) or, by the ".osim"
/// extension, an OpenSim model imported on the fly (osim_import.h); the import's report
/// (counts and one line per element left out or changed) goes to stderr, once per path.
/// Throws InputError as the readers do.
Model loadModelFile(const std::string& path);

}  // namespace somato::cli
