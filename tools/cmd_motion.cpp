// somato motion synth --model M.xml --out P.sto [--speeds-out U.sto] [--duration S] [--rate HZ]
// somato motion retarget --bvh F.bvh --map M.tsv --model M.xml --out Q.sto [--start S] [--end S]
//                        [--clamp] [--violations V.tsv] [--digits N]
// somato motion kick --model M.xml --out DIR [--rate HZ] [--seed N] [--noise MM]
//                    [--marker-map MAP]
//
// synth: the synthetic motion of core/motion/synthetic_motion.h; kick: the authored kick of
// core/motion/kick_motion.h with its synthesised markers (docs/default-motion.md).
#include <somato/core/io/files.h>
#include "cli.h"

#include <somato/core/io/pose_table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/motion/bvh.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/kick_motion.h>
#include <somato/core/motion/marker_map.h>
#include <somato/core/motion/marker_synthesis.h>
#include <somato/core/motion/retarget.h>
#include <somato/core/motion/synthetic_motion.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>

namespace somato::cli {

namespace {

const char* kRetargetUsage =
    "usage: somato motion retarget --bvh F.bvh --map M.tsv --model M.xml --out Q.sto\n"
    "         [--start S] [--end S] [--clamp] [--violations V.tsv] [--digits N]\n"
    "  Turns a BVH motion into pose coordinates of the model (docs/retargeting.md) through a\n"
    "  retargeting map (models/retarget/*.map.tsv). --start/--end: BVH time window (s; default:\n"
    "  the map's first_frame to the end). Joint-range violations are reported per coordinate\n"
    "  (all frames and amounts in V.tsv); --clamp clamps the coordinates into their ranges.\n"
    "  Q.sto loads in `somato inverse-dynamics` and `somato distribute`.\n";

int runRetarget(int argc, char** argv) {
  const std::string usage = kRetargetUsage;
  Args args(argc, argv, 3,
            {"--bvh", "--map", "--model", "--out", "--start", "--end", "--violations", "--digits"},
            {"--clamp"}, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const std::string out = args.required("--out");
  const int digits = args.digits();
  const Model model = loadModelFile(args.required("--model"));
  const Topology topo = buildTopology(model);
  const BvhFile bvh = readBvh(args.required("--bvh"));
  const RetargetMap map = readRetargetMap(args.required("--map"));
  const Retargeter retargeter(map, bvh, model, topo);
  RetargetOptions opt;
  opt.start_s = args.number("--start", -1);
  opt.end_s = args.number("--end", -1);
  opt.clamp = args.has("--clamp");
  if (args.has("--start") && opt.start_s < 0) throw UsageError("--start must be >= 0");
  if (args.has("--end") && opt.end_s < 0) throw UsageError("--end must be >= 0");
  RetargetResult res;
  try {
    res = retargeter.run(opt);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  Eigen::MatrixXd data(res.q.rows(), res.labels.size());
  for (size_t c = 0; c < res.labels.size(); ++c) data.col(c) = res.q.col(res.label_coordinate[c]);
  writeSto(makeTable("pose coordinates (rad, m) retargeted from " + bvh.path + " with " + map.path,
                     res.labels, res.time_s, data),
           out, digits);
  const int rows = static_cast<int>(res.time_s.size());
  std::cout << "retarget: " << rows << " frames (" << res.time_s[0] << " to "
            << res.time_s[rows - 1] << " s, BVH frames " << res.bvh_frame.front() << " to "
            << res.bvh_frame.back() << ") of " << res.labels.size() << " coordinates -> " << out
            << '\n';
  if (!res.unused_bvh_joints.empty()) {
    std::cout << "  BVH joints not used (" << res.unused_bvh_joints.size() << "):";
    for (const std::string& j : res.unused_bvh_joints) std::cout << ' ' << j;
    std::cout << '\n';
  }
  // Per coordinate: frames outside, largest excess and where.
  struct Worst {
    int frames = 0;
    double excess = 0, time = 0, value = 0, min = 0, max = 0;
  };
  std::map<std::string, Worst> worst;
  for (const RangeViolation& v : res.violations) {
    Worst& w = worst[v.coordinate];
    ++w.frames;
    if (v.excess() > w.excess) w = {w.frames, v.excess(), v.time_s, v.value, v.min, v.max};
  }
  if (worst.empty()) {
    std::cout << "  joint ranges: no coordinate outside its range\n";
  } else {
    std::cout << "  joint ranges: " << worst.size() << " coordinates outside their range in "
              << res.violations.size() << " coordinate-frames" << (opt.clamp ? " (clamped)" : "")
              << ":\n";
    for (const auto& [name, w] : worst) {
      const bool angle = name.find(".p") == std::string::npos;
      const double s = angle ? 180.0 / M_PI : 1.0;
      std::cout << "    " << std::left << std::setw(26) << name << std::right << std::setw(5)
                << w.frames << " frames, worst " << std::setprecision(3) << w.excess * s
                << (angle ? " deg" : " m") << " outside at " << w.time << " s (value "
                << w.value * s << ", range " << w.min * s << " to " << w.max * s << ")\n";
    }
  }
  if (args.has("--violations")) {
    const std::string vpath = args.get("--violations", "");
    std::ostringstream f;
    f << "# joint-range violations of the unclamped retargeted motion; SI units (rad, m)\n"
         "time_s\tbvh_frame\tcoordinate\tvalue\tmin\tmax\texcess\n";
    f << std::setprecision(10);
    for (const RangeViolation& v : res.violations)
      f << v.time_s << '\t' << res.bvh_frame[v.frame] << '\t' << v.coordinate << '\t' << v.value
        << '\t' << v.min << '\t' << v.max << '\t' << v.excess() << '\n';
    writeFileAtomically(vpath, f.str());
    std::cout << "  violations -> " << vpath << '\n';
  }
  return 0;
}

const char* kKickUsage =
    "usage: somato motion kick --model M.xml --out DIR [--rate HZ] [--seed N] [--noise MM]\n"
    "         [--marker-map MAP]\n"
    "  The built-in default motion (docs/default-motion.md): an authored right-foot instep kick\n"
    "  of human53 (2.8 s, ball contact at 1.68 s), sampled at HZ (default 100), and its\n"
    "  markers in a Z-up lab (mm) with Gaussian noise of MM mm RMS (default 1; 3-D\n"
    "  displacement) from seed N (default 1) and three occlusion gaps. Labels: the marker map's\n"
    "  (e.g. models/markers/plug_in_gait.map.tsv), else every model marker by its name.\n"
    "  Writes DIR/kick.sto (pose coordinates), DIR/kick_speeds.sto (generalized speeds),\n"
    "  DIR/kick.trc and DIR/kick.c3d (the same markers; gaps as missing).\n";

int runKick(int argc, char** argv) {
  Args args(argc, argv, 3, {"--model", "--out", "--rate", "--seed", "--noise", "--marker-map"}, {},
            kKickUsage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const auto start = std::chrono::steady_clock::now();
  const std::string out = args.required("--out");
  KickOptions options;
  options.rate_Hz = args.number("--rate", 100.0);
  if (!(options.rate_Hz >= 20) || !(options.rate_Hz <= 2000))
    throw UsageError("--rate must be between 20 and 2000 Hz");
  const int seed = args.integer("--seed", 1);
  if (seed < 0) throw UsageError("--seed must be >= 0");
  MarkerSynthesisOptions markers;
  markers.seed = static_cast<std::uint32_t>(seed);
  markers.noise_rms_m = args.number("--noise", 1.0) * 1e-3;
  if (!(markers.noise_rms_m >= 0) || markers.noise_rms_m > 0.1)
    throw UsageError("--noise must be between 0 and 100 mm");
  const Model model = loadModel(args.required("--model"));
  const Topology topo = buildTopology(model);
  std::vector<std::pair<std::string, std::string>> labels;
  if (args.has("--marker-map")) {
    const MarkerMap map = readMarkerMap(args.get("--marker-map", ""));
    // Entries whose model marker the model has (a map's body= markers are not synthesised).
    for (const MarkerMapEntry& e : map.entries)
      if (model.findMarker(e.model) >= 0) labels.push_back({e.experimental, e.model});
  } else {
    for (const Marker& m : model.markers) labels.push_back({m.name, m.name});
  }
  std::vector<MarkerGap> gaps;
  for (const MarkerGap& g : kickMarkerGaps())
    for (const auto& l : labels)
      if (l.first == g.label) gaps.push_back(g);
  markers.gaps = gaps;
  KickMotion kick;
  SynthesizedMarkers synth;
  try {
    kick = authorKick(model, topo, options);
    synth = synthesizeMarkers(model, topo, kick.motion, labels, markers);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string(e.what()) + " (model " + model.source_file + ")");
  }
  makeDirectory(out);
  const SampledMotion& m = kick.motion;
  writeSto(makeTable("authored kick of " + model.name + " (docs/default-motion.md)",
                     topo.coordinate_names, m.time_s, m.coordinates),
           out + "/kick.sto");
  writeSto(makeTable("generalized speeds of the authored kick of " + model.name, topo.dof_names,
                     m.time_s, m.speeds),
           out + "/kick_speeds.sto");
  writeTrc(markersToTrc(synth, "kick.trc"), out + "/kick.trc");
  writeC3d(markersToC3d(synth), out + "/kick.c3d");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const KickPhases& p = kick.phases;
  std::cout << "motion kick: " << m.time_s.size() << " frames at " << options.rate_Hz << " Hz ("
            << p.end_s << " s; single support " << p.right_off_s << "-" << p.right_on_s
            << " s, ball contact " << p.contact_s << " s), " << labels.size() << " markers, noise "
            << markers.noise_rms_m * 1e3 << " mm RMS, seed " << seed << ", " << gaps.size()
            << " gaps -> " << out << "/kick.sto, kick_speeds.sto, kick.trc, kick.c3d ("
            << std::setprecision(2) << seconds << " s)\n";
  return 0;
}

}  // namespace

int runMotion(int argc, char** argv) {
  const char* synth_usage =
      "usage: somato motion synth --model M.xml --out P.sto [--speeds-out U.sto]\n"
      "         [--duration S] [--rate HZ]\n"
      "  A smooth synthetic motion of every joint (default 2 s at 100 Hz): the pose\n"
      "  coordinates to P.sto, the generalized speeds to U.sto.\n";
  const std::string motion_usage =
      "usage: somato motion synth --model M.xml --out P.sto [options]\n"
      "       somato motion retarget --bvh F.bvh --map M.tsv --model M.xml --out Q.sto [options]\n"
      "       somato motion kick --model M.xml --out DIR [options]\n"
      "\n" +
      std::string(synth_usage) + "\n" + kRetargetUsage + "\n" + kKickUsage;
  setCurrentCommand("motion", motion_usage);
  if (argc < 3) throw UsageError("which motion subcommand?");
  const std::string sub = argv[2];
  if (sub == "--help" || sub == "-h") throw HelpRequest{motion_usage};
  if (sub == "retarget") return runRetarget(argc, argv);
  if (sub == "kick") return runKick(argc, argv);
  if (sub != "synth") throw UsageError("unknown motion subcommand '" + sub + "'");
  Args args(argc, argv, 3, {"--model", "--out", "--speeds-out", "--duration", "--rate"}, {},
            synth_usage);
  const Model model = loadModelFile(args.required("--model"));
  const Topology topo = buildTopology(model);
  const double duration = args.number("--duration", 2.0), rate = args.number("--rate", 100.0);
  if (!(duration > 0) || !(rate > 0)) throw UsageError("--duration and --rate must be > 0");
  const SampledMotion m = SyntheticMotion(model, topo).sample(duration, rate);
  const Eigen::VectorXd& time = m.time_s;
  const Eigen::MatrixXd &q = m.coordinates, &u = m.speeds;
  const int frames = static_cast<int>(time.size());
  const std::string out = args.required("--out");
  writeSto(makeTable("synthetic motion of " + model.name, topo.coordinate_names, time, q), out);
  std::cout << "motion: " << frames << " frames at " << rate << " Hz of " << topo.ncoord
            << " coordinates -> " << out;
  if (args.has("--speeds-out")) {
    writeSto(makeTable("generalized speeds of the synthetic motion of " + model.name,
                       topo.dof_names, time, u),
             args.get("--speeds-out", ""));
    std::cout << ", " << args.get("--speeds-out", "");
  }
  std::cout << '\n';
  return 0;
}

}  // namespace somato::cli
