// Tests of tools/cmd_model_import.cpp and of .osim model files in the other subcommands
// (tools/cli.cpp: loadModelFile), run as a user would.
#include <somato/core/io/osim_import.h>

#include "test_support.h"

#include <fstream>

namespace somato {
namespace cmd_model_import_test {

std::string bin() { return test::somatoBinary(); }

TEST(CmdModelImport, ImportsAndReportsWithFileAndLine) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  const std::string in = dir + "/opensim/arm26_tutorial/arm26.osim";
  const std::string out = test::tempDir("import") + "/arm26.xml";
  std::string text;
  ASSERT_EQ(test::run(bin() + " model import-osim " + in + " " + out, &text), 0) << text;
  EXPECT_NE(text.find("OpenSim Version 40000: 2 bodies, 2 joints, 2 coordinates, 6 muscles"),
            std::string::npos)
      << text;
  // The two warnings: the base body merged into ground, the marker on ground left out.
  EXPECT_NE(text.find(in + ":27: element 'Body' name='base'"), std::string::npos) << text;
  EXPECT_NE(text.find("element 'Marker' name='r_acromion': marker on ground"), std::string::npos)
      << text;
  EXPECT_NE(text.find("wrote " + out), std::string::npos) << text;
  const std::string xml = test::readFile(out);
  EXPECT_NE(xml.find("<somato_model"), std::string::npos);
  EXPECT_NE(xml.find("name=\"TRIlong\""), std::string::npos);
  EXPECT_NE(xml.find("name=\"r_ulna_radius_hand\""), std::string::npos);
}

TEST(CmdModelImport, BadFilesAreInputErrors) {
  const std::string d = test::tempDir("bad");
  const std::string bad = d + "/bad.osim";
  std::ofstream(bad) << "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"12000\">\n"
                        "<Model name=\"m\"/>\n</OpenSimDocument>\n";
  std::string text;
  EXPECT_EQ(test::run(bin() + " model import-osim " + bad + " " + d + "/out.xml", &text), 1);
  EXPECT_NE(
      text.find(bad + ":2: element 'OpenSimDocument': unsupported OpenSim file Version 12000"),
      std::string::npos)
      << text;
  EXPECT_FALSE(std::ifstream(d + "/out.xml").good());
  // The same file where another subcommand takes a model.
  EXPECT_EQ(test::run(bin() + " model check " + bad, &text), 1);
  EXPECT_NE(text.find("unsupported OpenSim file Version 12000"), std::string::npos) << text;
}

TEST(CmdModelImport, OsimFilesWorkWhereModelFilesDo) {
  SOMATO_REQUIRE_SHARED_DATA(dir);
  const std::string in = dir + "/opensim/gait10dof18musc/subject01.osim";
  std::string text;
  ASSERT_EQ(test::run(bin() + " model check " + in, &text), 0) << text;
  EXPECT_NE(text.find(in + ": ok (12 bodies, 0 virtual links, 18 wires, 0 cartilages, 39 markers)"),
            std::string::npos)
      << text;
  // The import's report goes to stderr once.
  EXPECT_NE(text.find(in + ": imported OpenSim Version 40000"), std::string::npos) << text;
}

}  // namespace cmd_model_import_test
}  // namespace somato
