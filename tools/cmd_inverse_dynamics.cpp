// somato inverse-dynamics --model M.xml --motion Q.sto [--cutoff HZ] [--rate HZ]
//                          [--loads L.sto] [--external-loads X.xml [--grf G.mot]]
//                          [--c3d T.c3d --platform N=body,...|auto] ... --out DIR [--digits N]
#include "cli.h"
#include "id_pipeline.h"

#include <somato/core/motion/c3d.h>
#include <somato/core/motion/external_loads.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/io/text.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>

namespace somato::cli {

std::vector<std::string> idOptionNames() {
  return {"--model",  "--motion",   "--cutoff",    "--rate",       "--loads",       "--external-loads",
          "--grf",    "--c3d",      "--platform",  "--body-map",   "--lab-frame",   "--lab-origin",
          "--loads-cutoff", "--platform-bodies", "--platform-markers", "--platform-threshold",
          "--platform-distance"};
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

}  // namespace

IdInputs idInputsFromArgs(const Args& args) {
  IdInputs in;
  in.model_path = args.required("--model");
  in.motion_path = args.required("--motion");
  in.loads_path = args.get("--loads", "");
  in.filter.cutoff_Hz = args.number("--cutoff", 6.0);
  in.filter.resample_rate_Hz = args.number("--rate", 0.0);
  if (in.filter.resample_rate_Hz < 0) throw UsageError("--rate must be >= 0");
  in.external_loads_path = args.get("--external-loads", "");
  in.grf_path = args.get("--grf", "");
  in.c3d_path = args.get("--c3d", "");
  if (!in.grf_path.empty() && in.external_loads_path.empty())
    throw UsageError("--grf needs --external-loads (the ExternalLoads .xml says which columns act on which body)");
  if (args.has("--platform") && in.c3d_path.empty()) throw UsageError("--platform needs --c3d");
  if (args.get("--platform", "") == "auto") {
    in.auto_platforms = true;
  } else if (args.has("--platform")) {
    for (const auto& [n, body] : pairList("--platform", args.get("--platform", ""))) {
      char* end = nullptr;
      const long k = std::strtol(n.c_str(), &end, 10);
      if (*end != 0 || k < 1 || k > 1000) throw UsageError("--platform: '" + n + "' is not a platform number (1, 2, ...)");
      in.platforms.emplace_back(static_cast<int>(k), body);
    }
  }
  if (!in.c3d_path.empty() && in.platforms.empty() && !in.auto_platforms)
    throw UsageError("--c3d needs --platform N=body[,N=body...] (which body stands on which plate) or --platform auto");
  for (const char* o : {"--platform-bodies", "--platform-markers", "--platform-threshold", "--platform-distance"})
    if (args.has(o) && !in.auto_platforms) throw UsageError(std::string(o) + " needs --platform auto");
  if (args.has("--platform-bodies"))
    in.platform_bodies = splitList("--platform-bodies", args.get("--platform-bodies", ""), ',', "body[,body...]");
  if (args.has("--platform-markers"))
    for (const auto& [body, list] : pairList("--platform-markers", args.get("--platform-markers", "")))
      in.platform_markers.emplace_back(body, splitList("--platform-markers", list, '+', "body=M1+M2[,...]"));
  in.platform_threshold_N = args.number("--platform-threshold", 20.0);
  if (!(in.platform_threshold_N > 0)) throw UsageError("--platform-threshold must be > 0 (N)");
  in.platform_distance_m = args.number("--platform-distance", 0.25);
  if (!(in.platform_distance_m > 0)) throw UsageError("--platform-distance must be > 0 (m)");
  if (args.has("--body-map")) in.body_map = pairList("--body-map", args.get("--body-map", ""));
  in.lab_frame = args.get("--lab-frame", "z-up");
  try {
    labToModelRotation(in.lab_frame);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--lab-frame: ") + e.what());
  }
  if (args.has("--lab-origin")) {
    const std::string t = args.get("--lab-origin", "");
    double v[3];
    int k = 0;
    std::size_t i = 0;
    while (k < 3 && i <= t.size()) {
      std::size_t j = t.find(',', i);
      if (j == std::string::npos) j = t.size();
      if (!parseDouble(t.substr(i, j - i), v[k]) || !std::isfinite(v[k])) break;
      ++k;
      i = j + 1;
    }
    if (k != 3 || i <= t.size()) throw UsageError("--lab-origin: expected x,y,z in metres, got '" + t + "'");
    in.lab_origin_m = Vec3(v[0], v[1], v[2]);
  }
  in.loads_cutoff_Hz = args.number("--loads-cutoff", 0.0);
  if (in.loads_cutoff_Hz < 0) throw UsageError("--loads-cutoff must be >= 0");
  return in;
}

namespace {

/// A load track resolved against the model and sampled on the motion's grid.
struct ResolvedLoad {
  int link = -1, force_link = -1, point_link = -1;  // -1 for the frames: ground
  bool has_force = true, has_point = false, has_torque = false;
  Eigen::MatrixXd values;  // frames x 9 (force, point, torque in their frames)
};

/// --platform auto: candidate points (marker centroids from the C3D, else body origins from
/// the motion, both in the model frame), the assignment (printed, its warnings kept) and the
/// tracks it gives.
std::vector<LoadTrack> automaticPlateTracks(const IdInputs& in, const C3dFile& c3d, const C3dLoadOptions& o,
                                            const SomatoSystem& system, const InverseDynamics& id,
                                            const FilteredMotion& motion, std::vector<Diagnostic>& warnings) {
  const Topology& topo = system.topology();
  std::vector<std::string> bodies = in.platform_bodies;
  if (bodies.empty())
    for (const Link& L : topo.links) {
      std::string n = L.name;
      for (char& ch : n) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (!L.is_virtual && (n.rfind("calcn", 0) == 0 || n.rfind("foot", 0) == 0)) bodies.push_back(L.name);
    }
  for (const auto& bm : in.platform_markers)
    if (std::find(bodies.begin(), bodies.end(), bm.first) == bodies.end()) bodies.push_back(bm.first);
  if (bodies.empty())
    throw InputError({{in.model_path, 0, "", "",
                       "--platform auto: the model has no body named calcn* or foot*; name the candidates "
                       "with --platform-bodies"}});
  std::vector<Diagnostic> problems;
  std::vector<int> links;
  for (const std::string& b : bodies) {
    try {
      links.push_back(id.loadLink(b));
    } catch (const std::invalid_argument& e) {
      problems.push_back({in.model_path, 0, "", "", "--platform auto: candidate body: " + std::string(e.what())});
    }
  }
  if (!problems.empty()) throw InputError(problems);
  std::vector<CandidatePoints> candidates;
  std::vector<std::size_t> from_motion;
  const Eigen::Index n = motion.time_s.size();
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const auto it = std::find_if(in.platform_markers.begin(), in.platform_markers.end(),
                                 [&](const auto& bm) { return bm.first == bodies[i]; });
    if (it != in.platform_markers.end()) {
      candidates.push_back(markerCentroidPoints(c3d, bodies[i], it->second, o));
    } else {
      CandidatePoints c;
      c.body = bodies[i];
      c.what = "body origin";
      c.time_s = motion.time_s;
      c.point_m.resize(3, n);
      candidates.push_back(std::move(c));
      from_motion.push_back(i);
    }
  }
  if (!from_motion.empty()) {
    SimTK::State state = system.makeDefaultState();
    for (Eigen::Index f = 0; f < n; ++f) {
      system.setCoordinates(state, motion.coordinates.row(f).transpose());
      system.system().realize(state, SimTK::Stage::Position);
      for (std::size_t i : from_motion) {
        const SimTK::Vec3 p = system.mobilizedBody(links[i]).getBodyOriginLocation(state);
        candidates[i].point_m.col(f) = Eigen::Vector3d(p[0], p[1], p[2]);
      }
    }
  }
  PlateAssignmentOptions ao;
  ao.force_threshold_N = in.platform_threshold_N;
  ao.max_distance_m = in.platform_distance_m;
  const PlateAssignment a = assignPlatesToBodies(plateSignalsFromC3d(c3d, o), candidates, ao, c3d.path);
  for (const PlateContact& c : a.contacts)
    if (c.candidate >= 0)
      std::cerr << "somato: " << c3d.path << ": force platform " << c.plate << ", " << c.start_s << "-" << c.end_s
                << " s: on '" << candidates[c.candidate].body << "' (" << candidates[c.candidate].what
                << ", median distance to the CoP " << c.median_distance_m << " m)\n";
  warnings.insert(warnings.end(), a.warnings.begin(), a.warnings.end());
  return loadTracksFromC3dAssignment(c3d, o, candidates, a);
}

std::vector<LoadTrack> gatherTracks(const IdInputs& in, const SomatoSystem& system, const InverseDynamics& id,
                                    const FilteredMotion& motion, std::vector<Diagnostic>& warnings) {
  std::vector<LoadTrack> tracks;
  if (!in.loads_path.empty()) {
    const Table t = readSto(in.loads_path);
    warnings.insert(warnings.end(), t.warnings.begin(), t.warnings.end());
    auto body_problem = [&](const std::string& body) -> std::string {
      try {
        id.loadLink(body);
        return "";
      } catch (const std::invalid_argument& e) {
        return e.what();
      }
    };
    for (LoadTrack& tr : loadTracksFromSomatoTable(t, in.loads_path, body_problem)) tracks.push_back(std::move(tr));
  }
  if (!in.external_loads_path.empty())
    for (LoadTrack& tr : readExternalLoads(in.external_loads_path, in.grf_path, &warnings))
      tracks.push_back(std::move(tr));
  if (!in.c3d_path.empty()) {
    const C3dFile c3d = readC3d(in.c3d_path);
    warnings.insert(warnings.end(), c3d.warnings.begin(), c3d.warnings.end());
    C3dLoadOptions o;
    o.plate_bodies = in.platforms;
    o.R_model_lab = labToModelRotation(in.lab_frame);
    o.lab_origin_in_model_m = in.lab_origin_m;
    for (LoadTrack& tr : in.auto_platforms ? automaticPlateTracks(in, c3d, o, system, id, motion, warnings)
                                           : loadTracksFromC3d(c3d, o))
      tracks.push_back(std::move(tr));
  }
  for (LoadTrack& tr : tracks)
    for (const auto& [from, to] : in.body_map) {
      if (tr.body == from) tr.body = to;
      if (tr.force_frame == from) tr.force_frame = to;
      if (tr.point_frame == from) tr.point_frame = to;
    }
  return tracks;
}

std::vector<ResolvedLoad> resolveLoads(const std::vector<LoadTrack>& tracks, const InverseDynamics& id,
                                       const Eigen::VectorXd& time_s, double cutoff_Hz,
                                       std::vector<std::string>& labels) {
  std::vector<Diagnostic> problems;
  std::vector<ResolvedLoad> out;
  auto frameLink = [&](const std::string& name, const LoadTrack& tr, const char* what) {
    if (name == "ground") return -1;
    try {
      return id.loadLink(name);
    } catch (const std::invalid_argument& e) {
      problems.push_back({"", 0, "", "", tr.source + ": " + what + ": " + e.what()});
      return -2;
    }
  };
  for (const LoadTrack& tr : tracks) {
    ResolvedLoad r;
    int bad = 0;
    try {
      r.link = id.loadLink(tr.body);
    } catch (const std::invalid_argument& e) {
      problems.push_back({"", 0, "", "", tr.source + ": applied to body: " + e.what()});
      bad = 1;
    }
    r.force_link = frameLink(tr.force_frame, tr, "force expressed in");
    r.point_link = tr.has_point ? frameLink(tr.point_frame, tr, "point expressed in") : -1;
    if (bad || r.force_link == -2 || r.point_link == -2) continue;
    r.has_force = tr.has_force;
    r.has_point = tr.has_point;
    r.has_torque = tr.has_torque;
    try {
      r.values = resampleLoadTrack(tr, time_s, cutoff_Hz);
    } catch (const InputError& e) {
      problems.insert(problems.end(), e.problems().begin(), e.problems().end());
      continue;
    }
    out.push_back(std::move(r));
  }
  if (!problems.empty()) throw InputError(problems);
  // Output labels: the body, or body_<name> when several loads act on one body.
  for (std::size_t k = 0; k < tracks.size(); ++k) {
    int same = 0;
    for (const LoadTrack& o : tracks) same += o.body == tracks[k].body;
    labels.push_back(same > 1 ? tracks[k].body + "_" + tracks[k].name : tracks[k].body);
  }
  return out;
}

}  // namespace

IdResults runIdPipeline(const SomatoSystem& system, const IdInputs& in,
                        const std::function<void(int, const SimTK::State&,
                                                 const Eigen::VectorXd&)>& per_frame) {
  const Topology& topo = system.topology();
  const Table table = readSto(in.motion_path);
  IdResults r;
  r.warnings = table.warnings;
  const Eigen::MatrixXd coords = poseCoordinatesFromTable(table, system.model(), topo, in.motion_path);
  try {
    r.motion = filterMotion(topo, table.time_s, coords, in.filter);
  } catch (const std::invalid_argument& e) {
    throw InputError({{in.motion_path, 0, "", "", e.what()}});
  }
  InverseDynamics id(system);
  VirtualLinkBalance vl(system);
  const int n = static_cast<int>(r.motion.time_s.size());
  const std::vector<LoadTrack> tracks = gatherTracks(in, system, id, r.motion, r.warnings);
  const std::vector<ResolvedLoad> loads =
      resolveLoads(tracks, id, r.motion.time_s, in.loads_cutoff_Hz, r.load_labels);
  for (const Diagnostic& w : r.warnings) std::cerr << "somato: warning: " << w.str() << "\n";
  r.applied_loads = Eigen::MatrixXd::Constant(n, 9 * static_cast<Eigen::Index>(loads.size()),
                                              std::numeric_limits<double>::quiet_NaN());
  std::vector<ExternalLoad> frame_loads(loads.size());
  r.tau = Eigen::MatrixXd::Constant(n, topo.ndof, std::numeric_limits<double>::quiet_NaN());
  r.failure.assign(n, "");
  r.vl_pose.resize(n);
  r.vl_speed.resize(n);
  SimTK::State state = system.makeDefaultState();
  Eigen::VectorXd q_links = system.getCoordinates(state), q(topo.ncoord), u(topo.ndof), tau;
  auto toEigen = [](const SimTK::Vec3& v) { return Vec3(v[0], v[1], v[2]); };
  auto toSimTK = [](const Eigen::Vector3d& v) { return SimTK::Vec3(v[0], v[1], v[2]); };
  for (int f = 0; f < n; ++f) {
    try {
      q = r.motion.coordinates.row(f).transpose();
      for (const Link& L : topo.links)
        if (L.is_virtual) q.segment(L.coord_offset, L.coord_count) = q_links.segment(L.coord_offset, L.coord_count);
      state.setTime(r.motion.time_s[f]);  // the frame's time (s): nominal-tension callbacks and messages see it
      system.setCoordinates(state, q);
      r.vl_pose[f] = vl.solvePoses(state);
      u = r.motion.speeds.row(f).transpose();
      system.setSpeeds(state, u);
      r.vl_speed[f] = vl.solveSpeeds(state);
      q_links = system.getCoordinates(state);
      r.motion.coordinates.row(f) = q_links.transpose();
      r.motion.speeds.row(f) = system.getSpeeds(state).transpose();
      for (std::size_t k = 0; k < loads.size(); ++k) {
        const ResolvedLoad& L = loads[k];
        const Eigen::Matrix<double, 1, 9> v = L.values.row(f);
        ExternalLoad& e = frame_loads[k];
        e.link = L.link;
        Vec3 F = v.segment<3>(0).transpose(), T = v.segment<3>(6).transpose();
        if (!L.has_force) F.setZero();
        if (!L.has_torque) T.setZero();
        if (L.force_link >= 0) {
          const SimTK::Rotation& R = system.mobilizedBody(L.force_link).getBodyRotation(state);
          F = toEigen(R * toSimTK(F));
          T = toEigen(R * toSimTK(T));
        }
        e.force_G_N = F;
        e.moment_G_Nm = T;
        if (L.has_point) {
          const Vec3 p = v.segment<3>(3).transpose();
          e.point_G_m = L.point_link >= 0
                            ? toEigen(system.mobilizedBody(L.point_link).getBodyTransform(state) * toSimTK(p))
                            : p;
        } else {
          e.point_G_m = toEigen(system.mobilizedBody(L.link).getBodyOriginLocation(state));
        }
        r.applied_loads.block<1, 3>(f, 9 * k) = e.force_G_N.transpose();
        r.applied_loads.block<1, 3>(f, 9 * k + 3) = e.point_G_m.transpose();
        r.applied_loads.block<1, 3>(f, 9 * k + 6) = e.moment_G_Nm.transpose();
      }
      id.compute(state, r.motion.accelerations.row(f).transpose(), frame_loads, tau);
      r.max_virtual_row = std::max(r.max_virtual_row, id.virtualLinkRowMaxAbs());
      r.tau.row(f) = tau.transpose();
      if (!r.vl_pose[f].converged) r.failure[f] = "virtual links: " + r.vl_pose[f].reason;
      if (per_frame) per_frame(f, state, tau);
    } catch (const std::exception& e) {
      r.failure[f] = e.what();
    }
  }
  return r;
}

int runInverseDynamics(int argc, char** argv) {
  std::vector<std::string> names = idOptionNames();
  names.insert(names.end(), {"--out", "--digits"});
  Args args(argc, argv, 2, names, {"--help"});
  if (args.has("--help")) {
    std::cout
        << "usage: somato inverse-dynamics --model M.xml --motion Q.sto [--cutoff HZ] [--rate HZ]\n"
           "         [--loads L.sto] [--external-loads X.xml [--grf G.mot]]\n"
           "         [--c3d T.c3d --platform N=body[,N=body...]|auto [--lab-frame z-up|y-up|R]\n"
           "          [--lab-origin x,y,z] [--platform-bodies B[,B...]] [--platform-markers B=M+M[,...]]\n"
           "          [--platform-threshold N] [--platform-distance M]]\n"
           "         [--body-map from=to[,...]] [--loads-cutoff HZ]\n"
           "         --out DIR [--digits N]\n"
           "  Q.sto: pose coordinates per frame (as `somato kinematics --pose`), any rate, may\n"
           "  be irregular (resampled at --rate Hz, default 1/median step). --cutoff: zero-lag\n"
           "  4th-order Butterworth cut-off (Hz, default 6; 0 = no filtering).\n"
           "  External loads (any combination; see docs/inverse-dynamics.md, External loads):\n"
           "  L.sto: columns <body>.fx .fy .fz (N), optional .mx .my .mz (N m) and .px .py .pz\n"
           "  (m, point of application; default body origin), all in ground.\n"
           "  X.xml: OpenSim ExternalLoads (ExternalForce: applied_to_body, *_expressed_in_body,\n"
           "  force/point/torque_identifier); data from its <datafile> or --grf G.mot.\n"
           "  T.c3d: force platforms, platform N (1-based) on the named body; lab axes to model\n"
           "  axes by --lab-frame (default z-up: lab Z up -> model Y up, X kept), lab origin at\n"
           "  --lab-origin (m, in model coordinates; default 0). --platform auto: each contact\n"
           "  (run of samples with |F| > --platform-threshold N, default 20) goes to the candidate\n"
           "  body nearest to the CoP (median over the contact, within --platform-distance m,\n"
           "  default 0.25); candidates --platform-bodies (default: bodies named calcn*/foot*),\n"
           "  their point the body origin from the motion or the centroid of C3D markers given by\n"
           "  --platform-markers (e.g. foot_r=RHEE+RTOE,foot_l=LHEE+LTOE).\n"
           "  --body-map renames the loads' bodies (e.g. calcn_r=foot_r). --loads-cutoff: low-pass\n"
           "  of the loads at their own rate before interpolation (Hz; default 0 = none, as OpenSim).\n"
           "  Writes DIR/tau.sto (generalized forces per DOF, N m / N), residuals.sto (free\n"
           "  joints' rows of tau), virtual_links.sto (balanced link poses, speeds and solver\n"
           "  status), motion.sto, speeds.sto, accelerations.sto (the smoothed motion), and with\n"
           "  loads loads.sto (applied loads in ground per frame: force N, point m, moment N m).\n";
    return 0;
  }
  if (!args.positional().empty()) throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const IdInputs in = idInputsFromArgs(args);
  const std::string out = args.required("--out");
  const int digits = args.digits();
  SomatoSystem system(loadModel(in.model_path));
  const Topology& topo = system.topology();
  const IdResults r = runIdPipeline(system, in);
  makeDirectory(out);
  const Eigen::VectorXd& time = r.motion.time_s;
  const int n = static_cast<int>(time.size());
  writeSto(makeTable("generalized forces tau_G (N m, N)", topo.dof_names, time, r.tau), out + "/tau.sto", digits);
  writeSto(makeTable("smoothed pose coordinates (rad, m)", topo.coordinate_names, time, r.motion.coordinates), out + "/motion.sto", digits);
  writeSto(makeTable("generalized speeds (rad/s, m/s)", topo.dof_names, time, r.motion.speeds), out + "/speeds.sto", digits);
  writeSto(makeTable("generalized accelerations (rad/s^2, m/s^2)", topo.dof_names, time, r.motion.accelerations), out + "/accelerations.sto", digits);
  if (!r.load_labels.empty()) {
    std::vector<std::string> labels;
    for (const std::string& b : r.load_labels)
      for (const char* x : {".fx", ".fy", ".fz", ".px", ".py", ".pz", ".mx", ".my", ".mz"}) labels.push_back(b + x);
    writeSto(makeTable("applied external loads in ground: force (N), point (m), moment (N m)", labels, time, r.applied_loads),
             out + "/loads.sto", digits);
  }
  std::vector<std::string> free_names;
  std::vector<int> free_dofs;
  std::vector<std::string> vl_names;
  std::vector<int> vl_cols, vl_dofs;
  for (const Link& L : topo.links) {
    if (L.is_virtual) {
      for (int i = 0; i < L.coord_count; ++i) {
        vl_names.push_back(topo.coordinate_names[L.coord_offset + i]);
        vl_cols.push_back(L.coord_offset + i);
      }
      for (int i = 0; i < L.dof_count; ++i) vl_dofs.push_back(L.dof_offset + i);
    } else if (L.type == JointType::Free) {
      for (int i = 0; i < 6; ++i) {
        free_names.push_back(topo.dof_names[L.dof_offset + i]);
        free_dofs.push_back(L.dof_offset + i);
      }
    }
  }
  Eigen::MatrixXd res(n, free_dofs.size());
  for (size_t j = 0; j < free_dofs.size(); ++j) res.col(j) = r.tau.col(free_dofs[j]);
  writeSto(makeTable("free-joint residuals (N m, N)", free_names, time, res), out + "/residuals.sto", digits);
  std::vector<std::string> vl_labels = vl_names;
  for (int d : vl_dofs) vl_labels.push_back(topo.dof_names[d]);
  vl_labels.insert(vl_labels.end(), {"pose_converged", "pose_iterations", "pose_residual", "speed_residual"});
  Eigen::MatrixXd vlm(n, vl_labels.size());
  for (int f = 0; f < n; ++f) {
    int c = 0;
    for (int col : vl_cols) vlm(f, c++) = r.motion.coordinates(f, col);
    for (int d : vl_dofs) vlm(f, c++) = r.motion.speeds(f, d);
    vlm(f, c++) = r.vl_pose[f].converged ? 1 : 0;
    vlm(f, c++) = r.vl_pose[f].iterations;
    vlm(f, c++) = r.vl_pose[f].max_residual;
    vlm(f, c++) = r.vl_speed[f].max_residual;
  }
  writeSto(makeTable("virtual links: balanced poses (rad, m), speeds (rad/s, m/s), solver status", vl_labels, time, vlm), out + "/virtual_links.sto", digits);
  int failed = 0;
  for (int f = 0; f < n; ++f)
    if (!r.failure[f].empty()) {
      ++failed;
      std::cerr << "somato inverse-dynamics: " << in.motion_path << ": frame " << f << " (time "
                << time[f] << " s): " << r.failure[f] << "\n";
    }
  std::cout << "inverse-dynamics: " << n - failed << " of " << n << " frames" << (r.motion.resampled ? " (resampled)" : "")
            << ", " << topo.ndof << " DOF, cut-off " << in.filter.cutoff_Hz << " Hz -> " << out
            << "/tau.sto, residuals.sto, virtual_links.sto\n";
  return failed ? 1 : 0;
}

}  // namespace somato::cli
