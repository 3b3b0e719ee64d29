// tools/results_input.cpp -- reading a `somato distribute` result (results_input.h).
#include "results_input.h"

#include <somato/core/io/pose_table.h>
#include <somato/core/io/table.h>
#include <somato/core/paths/wire_kinematics.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace somato::cli {

int DistributeResults::checkFrame(int frame) const {
  const int n = static_cast<int>(time_s.size());
  if (frame < 0 || frame >= n)
    throw InputError({{tensions_file, 0, "frame", "",
                       "frame " + std::to_string(frame) + " requested, the results have " +
                           std::to_string(n) + " frames (0.." + std::to_string(n - 1) + ")"}});
  return frame;
}

int DistributeResults::frameAtTime(double t_s) const {
  const int n = static_cast<int>(time_s.size());
  const double half = n > 1 ? 0.5 * (time_s[n - 1] - time_s[0]) / (n - 1) : 0.0;
  if (!std::isfinite(t_s) || t_s < time_s[0] - half - 1e-12 || t_s > time_s[n - 1] + half + 1e-12) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "time %.6g s requested, the results cover %.6g..%.6g s", t_s,
                  time_s[0], time_s[n - 1]);
    throw InputError({{tensions_file, 0, "time", "", buf}});
  }
  int best = 0;
  for (int k = 1; k < n; ++k)
    if (std::abs(time_s[k] - t_s) < std::abs(time_s[best] - t_s)) best = k;
  return best;
}

DistributeResults readDistributeResults(const std::string& dir, const std::string& method,
                                        const SomatoSystem& system) {
  namespace fs = std::filesystem;
  DistributeResults r;
  r.tensions_file = dir + "/tensions" + (method.empty() ? "" : "_" + method) + ".sto";
  r.pose_file = dir + "/pose.sto";
  if (!std::ifstream(r.tensions_file)) {
    std::string found;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      if (name.rfind("tensions", 0) == 0 && e.path().extension() == ".sto")
        found += (found.empty() ? "" : ", ") + name;
    }
    throw InputError({{r.tensions_file, 0, "file", "",
                       "cannot read it (results of `somato distribute --out " + dir + "`?" +
                           (found.empty() ? std::string(" the directory has no tensions*.sto")
                                          : " the directory has " + found +
                                                "; --method NAME reads tensions_NAME.sto") +
                           ")"}});
  }
  const Table tensions = readSto(r.tensions_file);
  const Table pose = readSto(r.pose_file);
  if (tensions.rows() < 1) throw InputError({{r.tensions_file, 0, "file", "", "has no frames"}});
  if (pose.rows() != tensions.rows())
    throw InputError({{r.pose_file, 0, "file", "",
                       std::to_string(pose.rows()) + " frames, but " + r.tensions_file + " has " +
                           std::to_string(tensions.rows())}});
  for (int k = 0; k < pose.rows(); ++k)
    if (std::abs(pose.time_s[k] - tensions.time_s[k]) > 1e-9 * (1 + std::abs(pose.time_s[k])))
      throw InputError(
          {{r.pose_file, 0, "time", "",
            "frame " + std::to_string(k) + " has time " + std::to_string(pose.time_s[k]) + " s, " +
                r.tensions_file + " has " + std::to_string(tensions.time_s[k]) + " s"}});
  r.time_s = tensions.time_s;
  r.q = poseCoordinatesFromTable(pose, system.model(), system.topology(), r.pose_file);
  const WirePaths paths(system.model(), system.topology());
  r.T_N.resize(tensions.rows(), paths.size());
  for (int i = 0; i < paths.size(); ++i) {
    const int c = tensions.findColumn(paths.names()[i]);
    if (c < 0)
      throw InputError({{r.tensions_file, 0, "column", paths.names()[i],
                         "no column for this path of the model (results of another model?)"}});
    r.T_N.col(i) = tensions.data.col(c);
  }
  return r;
}

}  // namespace somato::cli
