// Parsing of the options `somato inverse-dynamics` and `somato distribute` share (see
// analysis_args.h).
#include "analysis_args.h"

#include "marker_input.h"

#include <somato/core/io/table.h>
#include <somato/core/io/text.h>
#include <somato/core/motion/external_loads.h>

#include <cmath>
#include <cstdlib>
#include <iostream>

namespace somato::cli {

std::vector<std::string> analysisOptionNames() {
  return {"--model",
          "--motion",
          "--cutoff",
          "--rate",
          "--loads",
          "--external-loads",
          "--grf",
          "--c3d",
          "--platform",
          "--body-map",
          "--lab-frame",
          "--lab-up",
          "--lab-forward",
          "--lab-origin",
          "--loads-cutoff",
          "--platform-bodies",
          "--platform-markers",
          "--platform-threshold",
          "--platform-distance",
          "--floor",
          "--friction",
          "--floor-velocity"};
}

namespace {

/// Splits "a<sep>b<sep>c" into its items; an empty item is a UsageError naming the option and
/// what was expected.
std::vector<std::string> splitList(const std::string& option, const std::string& text, char sep,
                                   const std::string& expected) {
  std::vector<std::string> out = text::split(text, sep);
  for (const std::string& item : out)
    if (item.empty()) throw UsageError(option + ": expected " + expected + ", got '" + text + "'");
  return out;
}

/// Splits "a=b,c=d" into pairs (UsageError naming the option on a malformed item).
std::vector<std::pair<std::string, std::string>> pairList(const std::string& option,
                                                          const std::string& text) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const std::string& item : splitList(option, text, ',', "from=to[,from=to...]")) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
      throw UsageError(option + ": expected from=to[,from=to...], got '" + item + "'");
    out.emplace_back(item.substr(0, eq), item.substr(eq + 1));
  }
  return out;
}

/// "x,y,z": three finite numbers (UsageError naming the option and the unit otherwise).
Vec3 parseVec3(const std::string& option, const std::string& text, const std::string& unit) {
  Vec3 v;
  if (!somato::parseVec3(text, v))
    throw UsageError(option + ": expected x,y,z in " + unit + ", got '" + text + "'");
  return v;
}

}  // namespace

AnalysisArgs analysisArgsFromArgs(const Args& args) {
  AnalysisArgs a;
  a.model_path = args.required("--model");
  a.motion_path = args.required("--motion");
  AnalysisOptions& in = a.options;
  ExternalLoadsSpec& loads = in.loads;
  loads.somato_table_path = args.get("--loads", "");
  in.filter.cutoff_Hz = args.number("--cutoff", 6.0);
  in.filter.resample_rate_Hz = args.number("--rate", 0.0);
  if (in.filter.resample_rate_Hz < 0) throw UsageError("--rate must be >= 0");
  loads.opensim_xml_path = args.get("--external-loads", "");
  // `--grf predict`: ground reactions as unknowns of the distribution (no force plates);
  // any other value is the data file of --external-loads.
  const bool predict = args.get("--grf", "") == "predict";
  in.ground.predict = predict;
  loads.opensim_data_path = predict ? "" : args.get("--grf", "");
  if (args.has("--floor")) {
    if (!predict) throw UsageError("--floor needs --grf predict");
    const std::string floor = args.get("--floor", "");
    if (floor != "auto") {
      in.ground.floor_from_motion = false;
      in.ground.contact.floor_height_m = args.number("--floor", 0);
    }
  }
  if (args.has("--friction")) {
    if (!predict) throw UsageError("--friction needs --grf predict");
    in.ground.contact.friction_coefficient = args.number("--friction", 0.5);
  }
  if (args.has("--floor-velocity")) {
    if (!predict) throw UsageError("--floor-velocity needs --grf predict");
    Vec3& v = in.ground.contact.floor_velocity_G_m_per_s;
    v = parseVec3("--floor-velocity", args.get("--floor-velocity", ""), "m/s");
    if (std::abs(in.ground.contact.floor_normal_G.normalized().dot(v)) > 1e-9 * (1 + v.norm()))
      throw UsageError("--floor-velocity: the belt moves in the floor's plane (its component "
                       "along the floor normal, Y, must be 0)");
  }
  loads.c3d_path = args.get("--c3d", "");
  if (!loads.opensim_data_path.empty() && loads.opensim_xml_path.empty())
    throw UsageError(
        "--grf needs --external-loads (the ExternalLoads .xml says which columns act on which "
        "body)");
  if (args.has("--platform") && loads.c3d_path.empty()) throw UsageError("--platform needs --c3d");
  if (args.get("--platform", "") == "auto") {
    loads.plates.automatic = true;
  } else if (args.has("--platform")) {
    for (const auto& [n, body] : pairList("--platform", args.get("--platform", ""))) {
      char* end = nullptr;
      const long k = std::strtol(n.c_str(), &end, 10);
      if (*end != 0 || k < 1 || k > 1000)
        throw UsageError("--platform: '" + n + "' is not a platform number (1, 2, ...)");
      loads.plates.plates.emplace_back(static_cast<int>(k), body);
    }
  }
  if (!loads.c3d_path.empty() && loads.plates.plates.empty() && !loads.plates.automatic)
    throw UsageError(
        "--c3d needs --platform N=body[,N=body...] (which body stands on which plate) or "
        "--platform auto");
  for (const char* o :
       {"--platform-bodies", "--platform-markers", "--platform-threshold", "--platform-distance"})
    if (args.has(o) && !loads.plates.automatic)
      throw UsageError(std::string(o) + " needs --platform auto");
  if (args.has("--platform-bodies"))
    loads.plates.candidate_bodies =
        splitList("--platform-bodies", args.get("--platform-bodies", ""), ',', "body[,body...]");
  if (args.has("--platform-markers"))
    for (const auto& [body, list] :
         pairList("--platform-markers", args.get("--platform-markers", "")))
      loads.plates.candidate_markers.emplace_back(
          body, splitList("--platform-markers", list, '+', "body=M1+M2[,...]"));
  loads.plates.thresholds.force_threshold_N = args.number("--platform-threshold", 20.0);
  if (!(loads.plates.thresholds.force_threshold_N > 0))
    throw UsageError("--platform-threshold must be > 0 (N)");
  loads.plates.thresholds.max_distance_m = args.number("--platform-distance", 0.25);
  if (!(loads.plates.thresholds.max_distance_m > 0))
    throw UsageError("--platform-distance must be > 0 (m)");
  if (args.has("--body-map")) loads.body_map = pairList("--body-map", args.get("--body-map", ""));
  loads.lab_frame = args.get("--lab-frame", "z-up");
  try {
    labToModelRotation(loads.lab_frame);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--lab-frame: ") + e.what());
  }
  if (args.has("--lab-up") || args.has("--lab-forward")) {
    if (args.has("--lab-frame"))
      throw UsageError("give --lab-frame or --lab-up/--lab-forward, not both");
    if (loads.c3d_path.empty()) throw UsageError("--lab-up/--lab-forward need --c3d");
    const LabAxesArgs lab = labAxesFromArgs(args);
    loads.lab_frame = !lab.upGiven()        ? "auto"
                      : !lab.forwardGiven() ? "auto,up=" + lab.up
                                            : "up=" + lab.up + ",forward=" + lab.forward;
  }
  if (args.has("--lab-origin"))
    loads.lab_origin_m = parseVec3("--lab-origin", args.get("--lab-origin", ""), "metres");
  loads.cutoff_Hz = args.number("--loads-cutoff", 0.0);
  if (loads.cutoff_Hz < 0) throw UsageError("--loads-cutoff must be >= 0");
  return a;
}

AnalysisInput prepareAnalysis(const Analysis& analysis, const std::string& motion_path) {
  AnalysisInput input = analysis.prepare(motion_path);
  if (!input.lab_decision.empty()) std::cerr << "somato: " << input.lab_decision << "\n";
  if (input.plate_assignment)
    for (const std::string& line : input.plate_assignment->lines())
      std::cerr << "somato: " << line << "\n";
  for (const Diagnostic& w : input.warnings) std::cerr << "somato: warning: " << w.str() << "\n";
  if (analysis.groundContact())
    std::cerr << "somato: ground contact: " << input.floor_decision << "\n";
  return input;
}

AnalysisResult runAnalysis(const Analysis& analysis, const std::string& motion_path) {
  return analysis.run(prepareAnalysis(analysis, motion_path));
}

}  // namespace somato::cli
