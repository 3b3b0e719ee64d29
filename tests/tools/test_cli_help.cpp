// Tests of the command line's help and usage errors (tools/cli.cpp, tools/somato.cpp): every
// subcommand the top-level help lists answers --help with its own usage (exit 0); a usage
// error names the subcommand, says what was wrong, shows that subcommand's synopsis or points
// to its --help, and exits with status 2; the examples answer --help.
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace somato {
namespace cli_help_test {

std::string bin() { return test::somatoBinary(); }

bool startsWith(const std::string& text, const std::string& prefix) {
  return text.compare(0, prefix.size(), prefix) == 0;
}

/// The subcommands listed by `somato --help`: the lines indented by exactly two spaces name
/// a command and optionally its subcommands ("model info M.xml", "model generate | mirror |
/// scale ...", "simulate ..."); the words stop at the first token that is not a lowercase name.
std::vector<std::string> listedCommands(const std::string& help) {
  std::vector<std::string> commands;
  std::istringstream lines(help);
  std::string line;
  const std::regex word("[a-z][a-z-]*");
  while (std::getline(lines, line)) {
    if (line.size() < 3 || line.compare(0, 2, "  ") != 0 || line[2] == ' ') continue;
    std::istringstream tokens(line);
    std::vector<std::string> words;
    for (std::string t; tokens >> t;) {
      if (t == "|") continue;
      if (!std::regex_match(t, word)) break;
      words.push_back(t);
    }
    if (words.size() == 1) commands.push_back(words[0]);
    for (size_t k = 1; k < words.size(); ++k) commands.push_back(words[0] + " " + words[k]);
  }
  return commands;
}

std::vector<std::string> commands() {
  std::string help;
  EXPECT_EQ(test::run(bin() + " --help", &help), 0);
  return listedCommands(help);
}

TEST(CliHelp, TheTopLevelHelpListsEveryCommand) {
  const std::vector<std::string> listed = commands();
  for (const char* c : {"model info", "model check", "model export-mjcf", "model import-osim",
                        "model generate", "model mirror", "model moment-arms", "model picture",
                        "model scale", "simulate", "inverse-dynamics", "distribute", "plot", "ik",
                        "kinematics", "motion synth", "motion retarget", "motion kick", "picture",
                        "view"})
    EXPECT_NE(std::find(listed.begin(), listed.end(), c), listed.end()) << c;
  EXPECT_EQ(listed.size(), 20u);
}

TEST(CliHelp, EverySubcommandAnswersHelpWithItsUsage) {
  for (const std::string& c : commands())
    for (const char* flag : {"--help", "-h"}) {
      std::string out;
      EXPECT_EQ(test::run(bin() + " " + c + " " + flag, &out), 0) << c << " " << flag << "\n"
                                                                  << out;
      EXPECT_TRUE(startsWith(out, "usage: somato " + c + " ") ||
                  startsWith(out, "usage: somato " + c + "\n"))
          << c << " " << flag << ":\n"
          << out;
    }
  // The groups answer with the usage of their subcommands.
  std::string out;
  EXPECT_EQ(test::run(bin() + " model --help", &out), 0);
  EXPECT_TRUE(startsWith(out, "usage: somato model info M.xml\n")) << out;
  EXPECT_NE(out.find("somato model mirror"), std::string::npos) << out;
  EXPECT_EQ(test::run(bin() + " motion --help", &out), 0);
  EXPECT_TRUE(startsWith(out, "usage: somato motion synth")) << out;
  EXPECT_NE(out.find("somato motion retarget"), std::string::npos) << out;
}

TEST(CliHelp, HelpWinsOverOtherMistakesButNotAsAValue) {
  std::string out;
  EXPECT_EQ(test::run(bin() + " model info --bogus a.xml b.xml --help", &out), 0) << out;
  EXPECT_TRUE(startsWith(out, "usage: somato model info M.xml\n")) << out;
  // "--help" as the value of --out is a file name, not a request for help.
  EXPECT_EQ(test::run(bin() + " model export-mjcf " + test::modelPath("arm_biceps.xml") +
                          " --out --help --bogus",
                      &out),
            2)
      << out;
  EXPECT_NE(out.find("unknown option --bogus"), std::string::npos) << out;
}

TEST(CliHelp, AnUnknownOptionNamesTheSubcommandAndPointsToItsHelp) {
  for (const std::string& c : commands()) {
    std::string out;
    EXPECT_EQ(test::run(bin() + " " + c + " --no-such-option", &out), 2) << c << "\n" << out;
    EXPECT_TRUE(startsWith(out, "somato " + c + ": unknown option --no-such-option\n"))
        << c << ":\n"
        << out;
    EXPECT_NE(out.find("Run 'somato " + c + " --help'"), std::string::npos) << c << "\n" << out;
    // Not the top-level usage.
    EXPECT_EQ(out.find("usage: somato <command>"), std::string::npos) << c << "\n" << out;
    EXPECT_EQ(out.find("commands:"), std::string::npos) << c << "\n" << out;
  }
}

TEST(CliHelp, UsageErrorsShowTheSubcommandsSynopsis) {
  const std::string arm = test::modelPath("arm_biceps.xml");
  struct Case {
    std::string args, first_line, synopsis;
  };
  const std::vector<Case> cases = {
      // unknown options, with the nearest known option
      {"distribute --model " + arm + " --motoin q.sto --out d",
       "somato distribute: unknown option --motoin (did you mean '--motion'?)",
       "usage: somato distribute --model M.xml --motion Q.sto"},
      {"model export-mjcf " + arm + " --otu x.xml",
       "somato model export-mjcf: unknown option --otu (did you mean '--out'?)",
       "usage: somato model export-mjcf M.xml --out FILE"},
      {"model info --verbose " + arm, "somato model info: unknown option --verbose",
       "usage: somato model info M.xml"},
      // a missing required option
      {"simulate --model " + arm + " --out d",
       "somato simulate: missing required option --duration",
       "usage: somato simulate --model M.xml"},
      {"model export-mjcf " + arm, "somato model export-mjcf: missing required option --out",
       "usage: somato model export-mjcf M.xml --out FILE"},
      // bad values and an option without its value
      {"motion synth --model " + arm + " --out q.sto --duration abc",
       "somato motion synth: option --duration: 'abc' is not a finite number",
       "usage: somato motion synth --model M.xml --out P.sto"},
      {"plot --columns a --out p.svg --sto", "somato plot: option --sto needs a value",
       "usage: somato plot --sto"},
      {"model moment-arms --model " + arm + " --wire brachialis --dof elbow.angle --range 0:1",
       "somato model moment-arms: --range '0:1'", "usage: somato model moment-arms --model M.xml"},
      // the model file missing or given twice
      {"model info", "somato model info: expected one model file, got 0\n",
       "usage: somato model info M.xml"},
      {"model check a.xml b.xml",
       "somato model check: expected one model file, got 2 ('a.xml', ...)\n",
       "usage: somato model check M.xml"},
      {"model mirror --out x.xml", "somato model mirror: expected one model file, got 0\n",
       "usage: somato model mirror M.xml"},
      {"model import-osim a.osim",
       "somato model import-osim: expected IN.osim and OUT.xml (1 file name(s) given)\n",
       "usage: somato model import-osim IN.osim OUT.xml"},
      {"model generate extra --tables t --out x.xml",
       "somato model generate: unexpected argument 'extra'\n",
       "usage: somato model generate --tables DIR --out FILE.xml"},
      // unknown subcommands of the groups
      {"model frob", "somato model: unknown model subcommand 'frob'",
       "usage: somato model info M.xml"},
      {"motion frob", "somato motion: unknown motion subcommand 'frob'",
       "usage: somato motion synth"},
  };
  for (const Case& k : cases) {
    std::string out;
    EXPECT_EQ(test::run(bin() + " " + k.args, &out), 2) << k.args << "\n" << out;
    EXPECT_TRUE(startsWith(out, k.first_line)) << k.args << ":\n" << out;
    EXPECT_NE(out.find("\n" + k.synopsis), std::string::npos) << k.args << ":\n" << out;
    EXPECT_EQ(out.find("usage: somato <command>"), std::string::npos) << k.args << "\n" << out;
  }
  // A far-off option gets no guess.
  std::string out;
  EXPECT_EQ(test::run(bin() + " plot --zzzzzzzz 1", &out), 2);
  EXPECT_TRUE(startsWith(out, "somato plot: unknown option --zzzzzzzz\n")) << out;
}

TEST(CliHelp, ExamplesAnswerHelpWithTheirUsage) {
  for (const char* name : {"wire_kinematics", "gravity_drop", "hanging_statics"}) {
    const std::string path = std::string(SOMATO_BINARY_DIR) + "/bin/examples/" + name;
    if (!std::ifstream(path)) GTEST_SKIP() << "examples not built (SOMATO_BUILD_EXAMPLES=OFF)";
    for (const char* flag : {"--help", "-h"}) {
      std::string out;
      EXPECT_EQ(test::run(path + " " + flag, &out), 0) << name << "\n" << out;
      EXPECT_TRUE(startsWith(out, std::string("usage: ") + name + " [model.xml]")) << out;
    }
  }
  // A number argument that is not a number is a usage error (exit 2, with the usage), checked
  // before the model is loaded.
  const std::string dir = std::string(SOMATO_BINARY_DIR) + "/bin/examples/";
  const std::string arm = test::modelPath("arm_biceps.xml");
  struct Case {
    std::string command, message;
  };
  for (const Case& k : std::vector<Case>{
           {"gravity_drop " + arm + " - 2s", "gravity_drop: argument 3: '2s' is not a number"},
           {"gravity_drop " + arm + " - 0.1 qs warp", "gravity_drop: argument 5: "},
           {"hanging_statics " + arm + " - abc",
            "hanging_statics: argument 3: 'abc' is not a number"},
           {"hanging_statics " + arm + " - 1e-9 1e-3,x",
            "hanging_statics: argument 4: 'x' is not a number"}}) {
    std::string out;
    EXPECT_EQ(test::run(dir + k.command, &out), 2) << k.command << "\n" << out;
    EXPECT_TRUE(startsWith(out, k.message)) << k.command << ":\n" << out;
    EXPECT_NE(out.find("usage: "), std::string::npos) << out;
  }
}

}  // namespace cli_help_test
}  // namespace somato
