// The installed package works: `cmake --install` the build tree into a temporary prefix,
// then configure, build and run the out-of-tree project examples/consumer against it.
#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>

#include "test_support.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

namespace install_test {

/// Values of the main build's CMakeCache.txt ("NAME:TYPE=value").
std::map<std::string, std::string> readCache(const std::string& build_dir) {
  std::map<std::string, std::string> cache;
  std::ifstream in(build_dir + "/CMakeCache.txt");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == '/') continue;
    const auto colon = line.find(':'), eq = line.find('=');
    if (colon == std::string::npos || eq == std::string::npos || colon > eq) continue;
    cache[line.substr(0, colon)] = line.substr(eq + 1);
  }
  return cache;
}

std::string quote(const std::string& s) { return "'" + s + "'"; }

/// Runs a command; on failure records it with its output and returns false.
bool runStep(const std::string& what, const std::string& command, std::string* output = nullptr) {
  std::string out;
  const int status = somato::test::run(command, &out);
  if (output) *output = out;
  if (status != 0) {
    ADD_FAILURE() << what << " failed (exit " << status << "):\n" << command << "\n" << out;
    return false;
  }
  return true;
}

TEST(Install, ConsumerBuildsAgainstTheInstalledPackage) {
  const std::string build = SOMATO_BINARY_DIR;
  const std::string source = somato::test::sourceDir();
  auto cache = readCache(build);
  const std::string cmake = cache.count("CMAKE_COMMAND") ? cache["CMAKE_COMMAND"] : "cmake";
  const std::string tmp = somato::test::tempDir("install");
  const std::string prefix = tmp + "/prefix";

  // 1. Install the build tree.
  ASSERT_TRUE(runStep("cmake --install",
                      quote(cmake) + " --install " + quote(build) + " --prefix " + quote(prefix)));
  std::string libdir = "lib";
  for (const char* d : {"lib", "lib64", "lib/x86_64-linux-gnu"})
    if (fs::exists(prefix + "/" + d + "/cmake/somato/somatoConfig.cmake")) libdir = d;
  for (const std::string& f :
       {libdir + "/cmake/somato/somatoConfig.cmake",
        libdir + "/cmake/somato/somatoConfigVersion.cmake",
        libdir + "/cmake/somato/somatoTargets.cmake", std::string("include/somato/core/io/table.h"),
        std::string("include/somato/core/model/model_xml.h"),
        std::string("include/somato/plugin/system/system.h"),
        std::string("include/somato/plugin/kinematics/kinematics.h"), std::string("bin/somato"),
        std::string("share/somato/models/arm_biceps.xml")})
    EXPECT_TRUE(fs::exists(prefix + "/" + f)) << "not installed: " << f;
  // The package must not point back into the build or source tree.
  for (const auto& entry : fs::directory_iterator(prefix + "/" + libdir + "/cmake/somato")) {
    const std::string text = somato::test::readFile(entry.path().string());
    EXPECT_EQ(text.find(build + "/"), std::string::npos)
        << entry.path() << " refers to the build tree";
    EXPECT_EQ(text.find(source + "/core"), std::string::npos)
        << entry.path() << " refers to the source tree";
  }

  // 2. Configure and build examples/consumer against the installed prefix only.
  const std::string consumer_build = tmp + "/consumer-build";
  std::string configure = quote(cmake) + " -S " + quote(source + "/examples/consumer") + " -B " +
                          quote(consumer_build) + " -G Ninja -DCMAKE_BUILD_TYPE=Release" +
                          " -DCMAKE_PREFIX_PATH=" + quote(prefix);
  if (cache.count("CMAKE_MAKE_PROGRAM") && cache["CMAKE_GENERATOR"] == "Ninja")
    configure += " -DCMAKE_MAKE_PROGRAM=" + quote(cache["CMAKE_MAKE_PROGRAM"]);
  if (cache.count("CMAKE_CXX_COMPILER"))
    configure += " -DCMAKE_CXX_COMPILER=" + quote(cache["CMAKE_CXX_COMPILER"]);
  std::string out;
  ASSERT_TRUE(runStep("configuring examples/consumer", configure, &out));
  // It found this prefix's package, not another installed somato.
  EXPECT_EQ(fs::weakly_canonical(readCache(consumer_build)["somato_DIR"]),
            fs::weakly_canonical(prefix + "/" + libdir + "/cmake/somato"));
  ASSERT_TRUE(runStep("building examples/consumer",
                      quote(cmake) + " --build " + quote(consumer_build) + " -j 2"));

  // 3. Run it on the installed copy of arm_biceps.xml; compare with the library's own counts.
  const std::string model_path = prefix + "/share/somato/models/arm_biceps.xml";
  ASSERT_TRUE(runStep("running somato_consumer",
                      quote(consumer_build + "/somato_consumer") + " " + quote(model_path), &out));
  const somato::Model model = somato::loadModel(somato::test::modelPath("arm_biceps.xml"));
  const somato::Topology topology = somato::buildTopology(model);
  std::map<std::string, long> printed;
  std::istringstream lines(out);
  std::string key;
  long value;
  while (lines >> key >> value) printed[key] = value;
  ASSERT_TRUE(printed.count("ndof") && printed.count("nwires")) << out;
  EXPECT_EQ(printed["ndof"], topology.ndof) << out;
  EXPECT_EQ(printed["nwires"], static_cast<long>(model.wires.size())) << out;
  EXPECT_GT(topology.ndof, 0);
  EXPECT_GT(model.wires.size(), 0u);
}

}  // namespace install_test
