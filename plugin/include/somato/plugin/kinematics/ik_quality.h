// somato/plugin/kinematics/ik_quality.h -- quality report of a marker IK trial
// (docs/inverse-kinematics.md, section "Quality").
//
// Input: the per-frame results of MarkerIk::solveFrame (IkFrameResult: per-frame RMS, the
// per-marker errors e_i = |p_i - o_i| (m), status, coordinates on a range limit) for the
// frames of one trial. Output: the trial's numbers and a list of warnings, each naming the
// marker, frame and time it is about.
//
// Numbers (m): over the solved frames (status not NoData / NumericalFailure), the median,
// 95th percentile (nearest rank: the ceil(0.95 n)-th smallest) and maximum of the per-frame
// RMS; the largest e_i over all frames with its marker and frame; per marker its RMS
// sqrt(mean e_i^2) and maximum over the frames where it was used. A marker is *missing* in a
// frame when it takes part in the fit (known to the model, weight > 0) but was not used in
// that solved frame (NaN, invalid, or at exactly (0,0,0) in the file).
//
// Warnings (IkQuality::acceptable() is true when there is none):
//   MedianRms        median of the per-frame RMS > IkQualityOptions::max_median_rms_m
//   MarkerError      a marker's error exceeds its expected largest error (the marker map's
//                    max_error, else IkQualityOptions::default_max_marker_error_m) in some
//                    frame (one warning per marker: worst frame, number of frames above)
//   MarkerMissing    a marker is missing in some solved frames (which ones, how many)
//   MarkerNeverUsed  a marker is missing in every solved frame
//   DegenerateFrames frames whose markers were all at one point (IkFrameResult::degenerate)
//   FailedFrames     other failed frames (no marker, too few, solver failure), by status code
//   NotConverged     solved frames that hit the iteration limit (pose = last iterate)
// Coordinates pressed against a range limit are reported (name, frames) but not warnings.
#pragma once

#include <somato/plugin/kinematics/marker_ik.h>

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

namespace somato {

struct IkQualityOptions {
  /// Warn when the median per-frame RMS exceeds this (m). OpenSim's IK guideline: RMS below
  /// 2 cm for a good fit; 3 cm leaves room for soft-tissue artefact before calling it bad.
  double max_median_rms_m = 0.03;
  /// Expected largest error of a marker without its own value (m). OpenSim's IK guideline:
  /// the largest error of bony-landmark markers below 2-4 cm; the upper end, because markers
  /// on soft tissue and clusters move more than landmarks.
  double default_max_marker_error_m = 0.04;
  /// Expected largest error per model marker name (m), e.g. MarkerNameMapping::max_errors_m.
  std::map<std::string, double> max_marker_errors_m;
  /// The trial's label per model marker name where they differ (a marker map's experimental
  /// names, e.g. "R.Toe.Tip" for RTTP): warnings and the report then name "R.Toe.Tip (RTTP)".
  std::map<std::string, std::string> trial_labels;
};

/// What a warning is about (see the file comment).
enum class IkQualityIssue {
  MedianRms,
  MarkerError,
  MarkerMissing,
  MarkerNeverUsed,
  DegenerateFrames,
  FailedFrames,
  NotConverged
};
/// "median-rms", "marker-error", "marker-missing", "marker-never-used", "degenerate-frames",
/// "failed-frames", "not-converged".
const char* toString(IkQualityIssue issue);

/// One warning: a sentence naming marker, frame(s) and time.
struct IkQualityWarning {
  IkQualityIssue issue = IkQualityIssue::MedianRms;
  std::string marker;  ///< model marker it is about ("" if none)
  int frame = -1;      ///< the frame it points at (worst / first), -1 if none
  double time_s = 0;   ///< time of `frame` (s)
  std::string message;
};

/// Per-marker numbers over the solved frames.
struct IkMarkerQuality {
  std::string name;                 ///< model marker
  std::string label;                ///< "R.Toe.Tip (RTTP)" with a trial label, else name
  int frames_used = 0;              ///< solved frames in which it was fitted
  std::vector<int> missing_frames;  ///< solved frames in which it was missing
  double rms_m = 0;                 ///< sqrt(mean e^2) over frames_used (NaN if none)
  double max_m = 0;                 ///< max e over frames_used (NaN if none)
  int max_frame = -1;               ///< frame of max_m
  double expected_max_m = 0;        ///< threshold of the MarkerError warning (m)
  int frames_above = 0;             ///< frames where e > expected_max_m
};

/// A pose coordinate on a range limit in some solved frames.
struct IkCoordinateAtLimit {
  std::string coordinate;  ///< Topology::coordinate_names entry, e.g. "knee_r.rz"
  int frames = 0;          ///< number of frames at the limit
  int first_frame = -1;
};

/// The quality of one trial.
struct IkQuality {
  int frames = 0;       ///< all frames
  int solved = 0;       ///< frames with a pose (not failed)
  int with_status = 0;  ///< solved frames whose status is not Ok (underdetermined, ...)
  std::vector<int> failed_frames;
  std::vector<int> frames_with_missing;  ///< solved frames with at least one missing marker
  double median_rms_m = 0, p95_rms_m = 0, max_rms_m = 0;  ///< per-frame RMS (NaN if none)
  int max_rms_frame = -1;
  double max_error_m = 0;                   ///< largest marker error (NaN if none)
  std::string max_error_marker;             ///< its marker (IkMarkerQuality::label)
  int max_error_frame = -1;                 ///< its frame
  std::vector<IkMarkerQuality> markers;     ///< fitted markers, in the order of the file
  std::vector<IkCoordinateAtLimit> limits;  ///< by decreasing number of frames
  std::vector<IkQualityWarning> warnings;
  IkQualityOptions options;  ///< the thresholds it was assessed with

  bool acceptable() const { return warnings.empty(); }
  /// The marker named `name`, nullptr if absent.
  const IkMarkerQuality* findMarker(const std::string& name) const;
};

/// The report over `frames` (one IkFrameResult per frame, time_s of the same length).
/// `marker_names`: per row of IkFrameResult::marker_errors_m the model marker, "" for rows
/// that never take part (MarkerIk::fittedMarkerNames()); `coordinate_names`: the names of
/// IkFrameResult::limited_coordinates (Topology::coordinate_names). Throws
/// std::invalid_argument on inconsistent sizes.
IkQuality assessIkQuality(const std::vector<std::string>& marker_names,
                          const std::vector<std::string>& coordinate_names,
                          const std::vector<IkFrameResult>& frames, const Eigen::VectorXd& time_s,
                          const IkQualityOptions& options = {});
/// The same with the names from `ik` (the MarkerIk that solved the frames).
IkQuality assessIkQuality(const MarkerIk& ik, const std::vector<IkFrameResult>& frames,
                          const Eigen::VectorXd& time_s, const IkQualityOptions& options = {});

/// Human-readable report (the numbers above, a per-marker table, the coordinates at a limit
/// and the warnings), as `somato ik` writes to ik_quality.txt. `title` is its first line.
std::string formatIkQuality(const IkQuality& quality, const std::string& title);

/// "0-4, 7, 9-12" for sorted frame numbers (at most `max_items` runs, then ", ...").
std::string formatFrameList(const std::vector<int>& frames, int max_items = 8);

}  // namespace somato
