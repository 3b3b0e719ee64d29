// tools/results_input.h -- reading a `somato distribute --out DIR` result for pictures and the
// viewer: the tensions of every path (DIR/tensions.sto, or tensions_<method>.sto) and the pose
// of every frame (DIR/pose.sto), checked against the model (docs/pictures.md).
#pragma once

#include <somato/plugin/system/system.h>

#include <Eigen/Core>

#include <string>

namespace somato::cli {

/// One distribute result, frames x paths, paths in WirePaths order (wires, then cartilages).
struct DistributeResults {
  std::string tensions_file, pose_file;  ///< the files read
  Eigen::VectorXd time_s;                ///< per frame (s)
  Eigen::MatrixXd q;                     ///< frames x N_q pose coordinates (rad, m)
  Eigen::MatrixXd T_N;                   ///< frames x paths, tension (N)

  /// `frame` if it is in 0..frames-1, else InputError naming the tensions file and the range.
  int checkFrame(int frame) const;
  /// The frame nearest to t_s; InputError if t_s lies outside [first time - half a step,
  /// last time + half a step] (a time the results do not cover).
  int frameAtTime(double t_s) const;
};

/// Reads DIR/tensions.sto (or DIR/tensions_<method>.sto when `method` is not empty) and
/// DIR/pose.sto. Throws InputError naming the file when one is missing (listing the tension
/// files DIR has), a path of the model has no column, a pose column is unknown, or the two
/// files disagree in frames or times.
DistributeResults readDistributeResults(const std::string& dir, const std::string& method,
                                        const SomatoSystem& system);

}  // namespace somato::cli
