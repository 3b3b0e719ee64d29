// Command-line helpers shared by the examples: --help and number arguments.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>

namespace somato::examples {

/// True if the first argument asks for help (`--help` or `-h`); prints `usage` then.
inline bool helpRequested(int argc, char** argv, const char* usage) {
  if (argc < 2 || (std::string(argv[1]) != "--help" && std::string(argv[1]) != "-h")) return false;
  std::cout << usage;
  return true;
}

/// `text`, argument k of `program`, as a number; anything else is a usage error: the message
/// and `usage` go to standard error and the program exits with status 2.
inline double numberArgument(const std::string& text, int k, const char* program,
                             const char* usage) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size()) return v;
  } catch (const std::exception&) {
  }
  std::cerr << program << ": argument " << k << ": '" << text << "' is not a number\n" << usage;
  std::exit(2);
}

}  // namespace somato::examples
