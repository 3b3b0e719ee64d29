// somato kinematics --model M.xml --pose P.sto [--speeds U.sto] --out DIR [--digits N]
//                   [--virtual-links balanced|fixed]
// Per frame: the skeletal pose (and speeds) from the files, the virtual links balanced as the
// analysis balances them (VirtualLinkBalance, warm-started from the previous frame) or held at
// their default pose relative to their parents (fixed); then the paths' lengths, speeds and
// Jacobian, and the musculotendon units' lengths and speeds (musculotendonUnits).
#include "cli.h"

#include <somato/core/io/osim_import.h>
#include <somato/core/io/pose_table.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/musculotendon.h>
#include <somato/plugin/kinematics/kinematics.h>
#include <somato/plugin/kinematics/moment_arms.h>
#include <somato/plugin/virtual_links/virtual_links.h>

#include <cmath>
#include <iostream>
#include <memory>

namespace somato::cli {

int runKinematics(int argc, char** argv) {
  const std::string usage =
      "usage: somato kinematics --model M.xml --pose P.sto [--speeds U.sto] --out DIR"
      " [--digits N]\n"
      "       [--virtual-links balanced|fixed]\n"
      "  P.sto columns: pose coordinates (<joint>.rx/.ry/.rz rotation vector in the\n"
      "  parent joint frame, <joint>.px/.py/.pz, <joint>.angle); omitted ones take\n"
      "  the default pose. U.sto columns: generalized speeds (<joint>.wx ... .vz,\n"
      "  <joint>.angle), same frames as P.sto; omitted ones are zero.\n"
      "  Writes DIR/lengths.sto (m), DIR/speeds.sto (m/s, with --speeds) and\n"
      "  DIR/jacobian.csv (first frame; m/rad and m/m) and DIR/bodies.sto (world pose\n"
      "  of every body: <body>.px/.py/.pz origin in ground (m), <body>.rx/.ry/.rz\n"
      "  rotation vector of R_GB (rad)).\n"
      "  DIR/units.sto (m) and DIR/unit_speeds.sto (m/s, with --speeds): per muscle\n"
      "  its musculotendon unit (the muscle wire plus its tendons), named after it.\n"
      "  --virtual-links balanced (default): each frame's virtual links balanced as\n"
      "  `somato distribute` balances them; fixed: held at their default pose\n"
      "  relative to their parents.\n";
  Args args(argc, argv, 2,
            {"--model", "--pose", "--speeds", "--out", "--digits", "--virtual-links"}, {}, usage);
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const std::string model_path = args.required("--model"), pose_path = args.required("--pose");
  const std::string out = args.required("--out");
  const int digits = args.digits();
  const std::string vl_mode = args.get("--virtual-links", "balanced");
  if (vl_mode != "balanced" && vl_mode != "fixed")
    throw UsageError("--virtual-links must be balanced or fixed, not '" + vl_mode + "'");

  SomatoSystem system(loadModelFile(model_path));
  const Topology& topo = system.topology();
  const Table pose_table = readSto(pose_path);
  // OpenSim's coordinate files carry marker and force columns next to the coordinates.
  PoseTableOptions columns;
  columns.skip_unknown_columns = isOsimPath(model_path);
  const Eigen::MatrixXd coords =
      poseCoordinatesFromTable(pose_table, system.model(), topo, pose_path, columns);
  const bool with_speeds = args.has("--speeds");
  Eigen::MatrixXd speeds;
  if (with_speeds) {
    const std::string speeds_path = args.get("--speeds", "");
    const Table st = readSto(speeds_path);
    if (st.rows() != pose_table.rows())
      throw InputError({{speeds_path, 0, "", "",
                         "has " + std::to_string(st.rows()) + " frames but " + pose_path + " has " +
                             std::to_string(pose_table.rows())}});
    for (int f = 0; f < st.rows(); ++f)
      if (std::abs(st.time_s[f] - pose_table.time_s[f]) > 1e-9 * (1 + std::abs(st.time_s[f])))
        throw InputError({{speeds_path, 0, "row", "",
                           "frame " + std::to_string(f) + " at time " +
                               std::to_string(st.time_s[f]) + " s does not match " + pose_path +
                               " (time " + std::to_string(pose_table.time_s[f]) + " s)"}});
    speeds = speedsFromTable(st, system.model(), topo, speeds_path, columns);
  }
  makeDirectory(out);

  std::unique_ptr<VirtualLinkBalance> balance;
  std::unique_ptr<VirtualLinkWorkspace> balance_ws;
  if (vl_mode == "balanced" && !system.model().virtual_links.empty()) {
    balance = std::make_unique<VirtualLinkBalance>(system);
    balance_ws = std::make_unique<VirtualLinkWorkspace>(*balance);
  }
  const std::vector<MusculotendonUnit> units = musculotendonUnits(system.model());
  std::vector<std::string> unit_names;
  for (const MusculotendonUnit& u : units)
    unit_names.push_back(system.model().wires[u.muscle].name);
  StateWireKinematics kin(system);
  const int nframes = pose_table.rows(), nl = kin.paths().size();
  Eigen::MatrixXd lengths(nframes, nl), ldot(with_speeds ? nframes : 0, nl);
  Eigen::MatrixXd J0;
  const int nu = static_cast<int>(units.size());
  Eigen::MatrixXd unit_lengths(nframes, nu), unit_speeds(with_speeds ? nframes : 0, nu);
  const std::vector<std::string> body_labels = bodyPoseLabels(system.model());
  Eigen::MatrixXd body_poses(nframes, body_labels.size());
  std::vector<Mat3> R_GB;
  std::vector<Vec3> p_GB;
  Eigen::VectorXd body_row(body_labels.size());
  SimTK::State state = system.makeDefaultState();
  Eigen::VectorXd q, u, q_merged, q_links = system.getCoordinates(state);
  int done = 0, unbalanced = 0;
  std::string failure;
  for (int f = 0; f < nframes; ++f) {
    try {
      q = coords.row(f).transpose();
      if (balance) {  // skeletal q from the file; the links' from the previous frame
        state.setTime(pose_table.time_s[f]);
        if (with_speeds) u = speeds.row(f).transpose();
        const VirtualLinkBalance::FrameReport r = balance->balanceFrame(
            state, *balance_ws, q, with_speeds ? &u : nullptr, q_links, q_merged);
        if (!r.pose.ok() && unbalanced++ < 5)
          std::cerr << "kinematics: frame " << f << " (time " << pose_table.time_s[f]
                    << " s): virtual links: " << r.pose.status.message << "\n";
        if (with_speeds && !r.speed.ok() && unbalanced++ < 5)
          std::cerr << "kinematics: frame " << f << " (time " << pose_table.time_s[f]
                    << " s): virtual-link speeds: " << r.speed.status.message << "\n";
      } else {
        system.setCoordinates(state, q);
        if (with_speeds) system.setSpeeds(state, speeds.row(f).transpose());
        system.system().realize(state,
                                with_speeds ? SimTK::Stage::Velocity : SimTK::Stage::Position);
      }
      kin.compute(state, with_speeds);
    } catch (const std::exception& e) {
      failure = "frame " + std::to_string(f) + " (time " + std::to_string(pose_table.time_s[f]) +
                " s): " + e.what();
      break;
    }
    lengths.row(f) = kin.data().length_m.transpose();
    if (with_speeds) ldot.row(f) = kin.data().lengthening_speed_m_per_s.transpose();
    if (f == 0) J0 = Eigen::MatrixXd(kin.data().J);
    for (size_t k = 0; k < units.size(); ++k) {
      double l = 0, v = 0;
      for (int w : units[k].wires) {
        l += kin.data().length_m[w];
        if (with_speeds) v += kin.data().lengthening_speed_m_per_s[w];
      }
      unit_lengths(f, k) = l;
      if (with_speeds) unit_speeds(f, k) = v;
    }
    computeBodyPoses(system, state, R_GB, p_GB);
    bodyPoseRow(R_GB, p_GB, body_row);
    body_poses.row(f) = body_row.transpose();
    done = f + 1;
  }
  // Everything computed so far is written, even after a failure.
  const Eigen::VectorXd time = pose_table.time_s.head(done);
  writeSto(makeTable("wire lengths (m)", kin.paths().names(), time, lengths.topRows(done)),
           out + "/lengths.sto", digits);
  if (with_speeds)
    writeSto(
        makeTable("wire lengthening speeds (m/s)", kin.paths().names(), time, ldot.topRows(done)),
        out + "/speeds.sto", digits);
  writeSto(
      makeTable("musculotendon unit lengths (m)", unit_names, time, unit_lengths.topRows(done)),
      out + "/units.sto", digits);
  if (with_speeds)
    writeSto(makeTable("musculotendon unit lengthening speeds (m/s)", unit_names, time,
                       unit_speeds.topRows(done)),
             out + "/unit_speeds.sto", digits);
  writeSto(makeTable("body world poses (m, rad)", body_labels, time, body_poses.topRows(done)),
           out + "/bodies.sto", digits);
  if (done > 0) {
    std::vector<std::string> header = {"wire"};
    header.insert(header.end(), topo.dof_names.begin(), topo.dof_names.end());
    writeCsv(out + "/jacobian.csv", header, kin.paths().names(), J0, digits);
  }
  std::cout << "kinematics: " << done << " of " << nframes << " frames, " << nl << " wires, "
            << topo.ndof << " DOF -> " << out << "/lengths.sto"
            << (with_speeds ? ", speeds.sto" : "") << ", jacobian.csv, bodies.sto, units.sto"
            << (with_speeds ? ", unit_speeds.sto" : "") << " (virtual links " << vl_mode << ")\n";
  if (unbalanced > 0)
    std::cerr << "kinematics: " << unbalanced
              << " virtual-link solve(s) did not converge (the links keep the best iterate)\n";
  if (!failure.empty()) throw std::runtime_error(failure);
  return 0;
}

}  // namespace somato::cli
