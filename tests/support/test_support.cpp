#include "test_support.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace somato::test {

std::string sourceDir() { return SOMATO_SOURCE_DIR; }

std::string modelPath(const std::string& file) { return sourceDir() + "/models/" + file; }

std::string sharedDataDir() {
  const char* env = std::getenv("SOMATO_SHARED_DATA");
  fs::path p = env ? fs::path(env) : fs::path(sourceDir()) / ".." / "shared" / "data";
  std::error_code ec;
  if (fs::is_directory(p, ec)) return fs::weakly_canonical(p).string();
  return "";
}

std::string tempDir(const std::string& name) {
  // One folder per test: CTest runs the tests of a program in parallel processes, and two
  // tests asking for the same name must not remove each other's files.
  fs::path p = fs::path(SOMATO_BINARY_DIR) / "test_tmp";
  if (const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info())
    p /= std::string(t->test_suite_name()) + "." + t->name();
  p /= name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string somatoBinary() {
  const char* env = std::getenv("SOMATO_BIN");
  if (env && *env) return env;
  return std::string(SOMATO_BINARY_DIR) + "/bin/somato";
}

int run(const std::string& command, std::string* output) {
  std::string cmd = command + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buf;
  std::string out;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  int status = pclose(pipe);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void distributeSyntheticArm(const std::string& dir) {
  const std::string bin = somatoBinary(), arm = modelPath("arm_biceps.xml");
  std::string out;
  ASSERT_EQ(run(bin + " motion synth --model " + arm + " --out " + dir +
                    "/q.sto --duration 0.05 --rate 100",
                &out),
            0)
      << out;
  ASSERT_EQ(run(bin + " distribute --model " + arm + " --motion " + dir + "/q.sto --out " + dir +
                    "/d",
                &out),
            0)
      << out;
}

}  // namespace somato::test
