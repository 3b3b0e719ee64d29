// Shared helpers for somato's tests.
#pragma once

#include <somato/core/model/diagnostics.h>

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace somato::test {

/// The repository's root (compile-time).
std::string sourceDir();
/// A file in the repository, e.g. modelPath("arm_biceps.xml") -> <repo>/models/arm_biceps.xml.
std::string modelPath(const std::string& file);
/// ../shared/data next to the repository, or "" if it is absent.
std::string sharedDataDir();
/// A fresh empty temporary directory <build>/test_tmp/<Suite>.<Test>/<name> (one per test, so
/// tests running in parallel never share one; removed by nobody).
std::string tempDir(const std::string& name);
/// Reads a whole file; throws std::runtime_error if it cannot.
std::string readFile(const std::string& path);
/// The path of the built `somato` program (environment SOMATO_BIN, set by CTest).
std::string somatoBinary();
/// Runs a shell command, returns its exit status and captures stdout+stderr into `output`.
int run(const std::string& command, std::string* output = nullptr);

/// Runs `somato motion synth` (arm_biceps.xml, 0.05 s at 100 Hz: 6 frames) into dir/q.sto and
/// `somato distribute` on it into dir/d; a failing command fails the test with its output.
void distributeSyntheticArm(const std::string& dir);

/// Expects `fn` to throw somato::InputError whose text contains every string in `parts`.
template <class F>
void expectInputError(F fn, const std::vector<std::string>& parts) {
  try {
    fn();
    ADD_FAILURE() << "no InputError thrown (expected: " << parts[0] << ")";
  } catch (const InputError& e) {
    const std::string what = e.what();
    for (const std::string& p : parts) EXPECT_NE(what.find(p), std::string::npos) << what;
  }
}

}  // namespace somato::test

/// In a test body: sets `var` to ../shared/data, or skips the test with a message when it is
/// absent -- except with CI=true, where its absence is a failure.
#define SOMATO_REQUIRE_SHARED_DATA(var)                                                     \
  std::string var = ::somato::test::sharedDataDir();                                        \
  if (var.empty()) {                                                                        \
    const char* ci_ = std::getenv("CI");                                                    \
    if (ci_ && std::string(ci_) == "true") FAIL() << "../shared/data is missing (CI=true)"; \
    GTEST_SKIP() << "../shared/data not found next to the repository: skipping";            \
  }
