// somato -- the command-line program. Subcommands:
//   somato model info|check|export-mjcf ...   model files (cmd_model.cpp)
//   somato kinematics ...                      wire lengths, speeds, Jacobian (cmd_kinematics.cpp)
//   somato motion synth|retarget|kick ...      synthetic motions, BVH retargeting, the default kick
//                                              (cmd_motion.cpp)
#include "cli.h"

#include <somato/core/model/diagnostics.h>

#include <cstring>
#include <iostream>

namespace somato::cli {
int runModel(int argc, char** argv);            // argv[1] == "model"
int runKinematics(int argc, char** argv);       // argv[1] == "kinematics"
int runMotion(int argc, char** argv);           // argv[1] == "motion"
int runSimulate(int argc, char** argv);         // argv[1] == "simulate" (cmd_simulate.cpp)
int runInverseDynamics(int argc, char** argv);  // "inverse-dynamics" (cmd_inverse_dynamics.cpp)
int runDistribute(int argc, char** argv);       // argv[1] == "distribute" (cmd_distribute.cpp)
int runIk(int argc, char** argv);               // argv[1] == "ik" (cmd_ik.cpp)
int runPlot(int argc, char** argv);             // argv[1] == "plot" (cmd_plot.cpp)
int runResultsPicture(int argc, char** argv);   // argv[1] == "picture" (cmd_picture.cpp)
int runView(int argc, char** argv);             // argv[1] == "view" (cmd_view.cpp)
}  // namespace somato::cli

namespace {
const char* kUsage =
    "usage: somato <command> [options]\n"
    "\n"
    "commands:\n"
    "  model info M.xml          dimensions of a model (the paper's Table 1 layout)\n"
    "  model check M.xml         validate a model; print every problem (exit 1 if any)\n"
    "  model export-mjcf M.xml --out M.mjcf.xml\n"
    "                            write the model as MuJoCo MJCF (spatial tendons)\n"
    "  model import-osim IN.osim OUT.xml\n"
    "                            import an OpenSim model (.osim works wherever M.xml does)\n"
    "  model generate | mirror | moment-arms | picture | scale ...\n"
    "                            author and scale models: see 'somato model --help'\n"
    "  simulate ...              forward dynamics (gravity drop): see 'somato simulate --help'\n"
    "  inverse-dynamics ...      joint torques from a motion\n"
    "  distribute ...            wire tensions from a motion (physiological criteria or the\n"
    "                            paper's QP/LP), reserves, predicted ground reactions\n"
    "  plot --sto F.sto --columns a,b --out P.svg|P.png\n"
    "                            line plots of .sto columns over time\n"
    "  picture --model M.xml --results DIR --out F.png|F.svg\n"
    "                            a frame of distribute's results: wires coloured by tension\n"
    "  view --model M.xml --results DIR --out V.html\n"
    "                            a 3-D player of the results in one HTML file\n"
    "  ik --model M.xml --markers T.trc|T.c3d --out DIR\n"
    "                            marker inverse kinematics: see 'somato ik --help'\n"
    "  kinematics --model M.xml --pose P.sto [--speeds U.sto] --out DIR [--digits N]\n"
    "                            wire lengths (lengths.sto), lengthening speeds (speeds.sto)\n"
    "                            and the length Jacobian of the first frame (jacobian.csv)\n"
    "  motion synth --model M.xml --out P.sto [--speeds-out U.sto] [--duration S]\n"
    "               [--rate HZ]  a smooth synthetic motion of every joint\n"
    "  motion retarget --bvh F.bvh --map M.tsv --model M.xml --out Q.sto [--start S] [--end S]\n"
    "                            a BVH motion as pose coordinates of the model\n"
    "  motion kick --model M.xml --out DIR [--rate HZ] [--seed N] [--noise MM]\n"
    "                            the built-in default motion: an authored kick with its markers\n"
    "\n"
    "Units are SI (m, kg, s, N, rad). Run 'somato <command> --help' for details.\n";
}  // namespace

int main(int argc, char** argv) {
  using namespace somato::cli;
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::cout << kUsage;
    return argc < 2 ? 2 : 0;
  }
  const std::string cmd = argv[1];
  try {
    if (cmd == "model") return runModel(argc, argv);
    if (cmd == "kinematics") return runKinematics(argc, argv);
    if (cmd == "motion") return runMotion(argc, argv);
    if (cmd == "simulate") return runSimulate(argc, argv);
    if (cmd == "inverse-dynamics") return runInverseDynamics(argc, argv);
    if (cmd == "distribute") return runDistribute(argc, argv);
    if (cmd == "ik") return runIk(argc, argv);
    if (cmd == "plot") return runPlot(argc, argv);
    if (cmd == "picture") return runResultsPicture(argc, argv);
    if (cmd == "view") return runView(argc, argv);
    if (cmd == "--version") {
      std::cout << "somato 0.1.0\n";
      return 0;
    }
    throw UsageError("unknown command '" + cmd + "'");
  } catch (const HelpRequest& h) {
    std::cout << h.usage;
    return 0;
  } catch (const UsageError& e) {
    if (currentCommand().name.empty())
      std::cerr << "somato: " << e.what() << "\n\n" << kUsage;
    else
      std::cerr << usageErrorText(currentCommand(), e.what());
    return 2;
  } catch (const somato::InputError& e) {
    std::cerr << e.what();
    if (*e.what() && e.what()[std::strlen(e.what()) - 1] != '\n') std::cerr << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "somato: error: " << e.what() << '\n';
    return 1;
  }
}
