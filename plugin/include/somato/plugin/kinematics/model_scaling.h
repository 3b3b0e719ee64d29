// somato/plugin/kinematics/model_scaling.h -- scaling a model to a subject from a static trial
// and the subject's mass and height, and placing the markers (OpenSim's Scale tool with its
// ModelScaler and MarkerPlacer; docs/scaling.md).
//
// Scale setup (a text file, TSV or blanks, '#' comments):
//     stature <m>                                   the model's stature (for height scaling)
//     measurement <name> <A>-<B>[,<C>-<D>...] bodies=<b>[,<b>...] [axes=xyz]
// A measurement's marker pairs name MODEL markers; `bodies` lists body names or `@region` (every
// body of that Body::region); `axes` the body axes it scales (any of x, y, z; default xyz).
// Every (body, axis) takes its factor from at most one measurement.
//
// Factors. For measurement m with pairs (A_i, B_i):
//     s_m = mean_i  e_i / d_i,   e_i = mean over the static frames of |o_A - o_B|  (experiment)
//                                 d_i = mean over the static frames of |p_A(q_f) - p_B(q_f)|
// where q_f is the IK pose of frame f of the model being scaled. OpenSim takes d at the default
// pose, which needs a standing static trial; for pairs that span joints and a trial that is not
// a standing pose (the first frames of a walk) the pose matters, so d is taken at the IK pose
// and the factors are iterated: IK on the model -> s -> scale -> IK on the scaled model ->
// s <- s * (its ratios) -> ... until every ratio is within ModelScalingOptions::tolerance of 1
// (at most `passes` updates; the pose's compensation for wrong lengths makes it a fixed-point
// iteration that converges linearly, docs/scaling.md gives the counts).
// Bodies (axes) no measurement covers take the height factor  subject height / model stature
// when a height is given, else 1 (unscaled). Virtual links follow their body (core/model/scale.h).
// Masses: the model's mass distribution scaled to the subject's mass.
//
// Marker placement (after scaling): IK on every static frame, then each marker to be placed gets
// the mean over the frames of the observed position expressed in its body's frame,
//     p_BM = mean_f R_GB(q_f)^T (o_f - p_GB(q_f)),
// the IK poses q_f from the markers that are not placed (ModelScalingOptions::
// place_from_fixed_markers, the default for placing created markers: one round), or from every
// marker, repeated with the moved markers (IK poses shift as markers move) until no marker moves
// more than placement_tolerance_m (at most `passes` rounds). Averaging in the body frame (OpenSim
// averages the marker positions in the lab first) keeps a moving trial's placement sharp.
#pragma once

#include <somato/core/model/scale.h>
#include <somato/plugin/kinematics/marker_ik.h>

#include <optional>
#include <set>
#include <string>
#include <vector>

namespace somato {

/// One measurement of a scale setup (see the file comment).
struct ScaleMeasurement {
  std::string name;
  std::vector<std::pair<std::string, std::string>> marker_pairs;  ///< model marker names
  std::vector<std::string> bodies;    ///< body names or "@region" as written
  bool axes[3] = {true, true, true};  ///< body axes x, y, z the factor applies to
  int line = 0;                       ///< line in the setup file
};

struct ScaleSetup {
  std::string file;                       ///< path it was read from (for messages)
  std::optional<double> model_stature_m;  ///< "stature" line (m)
  std::vector<ScaleMeasurement> measurements;
};

/// Reads / parses a scale setup. Throws InputError listing every problem with file:line
/// (unknown directive or key, bad number, bad pair, bad axes, duplicate name, no pairs or
/// bodies).
ScaleSetup readScaleSetup(const std::string& path);
ScaleSetup parseScaleSetup(const std::string& text, const std::string& file_label);

/// The bodies a measurement applies to in `model` (names; "@region" expanded). Throws
/// InputError (setup file:line) for an unknown body or region.
std::vector<std::string> measurementBodies(const ScaleSetup& setup, const ScaleMeasurement& m,
                                           const Model& model);

enum class MarkerPlacement { None, Created, All };

/// The IK options ModelScalingOptions starts from: all joints with markers beyond them,
/// regularization 1e-3 (m^2/rad^2).
IkOptions scalingIkOptions();

struct ModelScalingOptions {
  double mass_kg = 0;              ///< subject mass (kg); <= 0: the model's masses are kept
  std::optional<double> height_m;  ///< subject height (m), for bodies no measurement covers
  /// The model's stature (m) for the height factor; empty: the setup's "stature" line.
  std::optional<double> model_stature_m;
  bool scale_max_force = false;  ///< ScaleOptions::scale_max_force
  MarkerPlacement placement = MarkerPlacement::Created;
  /// The markers MarkerPlacement::Created moves (e.g. the ones a marker map created).
  std::set<std::string> created_markers;
  /// Most scale passes (>= 1) and marker-placement rounds, see the file comment.
  int passes = 20;
  /// The scale passes stop when every measurement's ratio is within this of 1.
  double tolerance = 1e-5;
  /// Placement stops when no marker moved more than this (m) in a round.
  double placement_tolerance_m = 1e-5;
  /// MarkerPlacement::Created: the IK poses of the placement come from the markers that are not
  /// placed (weight 0 for the placed ones; at least 3 observed), in one round. A cluster's
  /// first-guess position then cannot bend the joints it spans: with every marker in the fit
  /// the regularisation pulls those joints towards the default pose and the clusters are placed
  /// to match (on a walk the swing leg's knee). false: every marker, iterated (OpenSim's
  /// MarkerPlacer uses one fit with every marker).
  bool place_from_fixed_markers = true;
  /// IK for marker placement and the reported fits. The default solves every joint with a
  /// marker beyond it (IkOptions::joints empty), regularised towards the default pose with
  /// 1e-3 m^2/rad^2, so that a spine or shoulder girdle the markers see only as a whole
  /// (head, acromia) bends to them. The model distances of the measurements use these options
  /// too, except that with joints empty they solve determinedJoints() of the unscaled model
  /// without regularization: a spine free to bend would absorb its own scale (the pose, not the
  /// length, would close the gap and the passes would drift).
  IkOptions ik = scalingIkOptions();
  std::string name;  ///< name of the scaled model (empty: the input's)
};

/// The static frames: per column the model marker it observes ("" = unused) and the
/// positions in the model's ground frame (m; frames x 3 columns; NaN = missing).
struct StaticTrial {
  std::vector<std::string> marker_names;
  Eigen::MatrixXd xyz_m;
};

/// One marker pair of a measurement: experimental and model distances (m).
struct MeasuredPair {
  std::string a, b;
  double experimental_m = 0;    ///< mean over the static frames
  double model_unscaled_m = 0;  ///< the input model at its IK poses
  double model_scaled_m = 0;    ///< the scaled model (before placement) at its IK poses
};

struct MeasurementResult {
  std::string name;
  double factor = 1;      ///< s_m after the last pass
  double last_ratio = 1;  ///< the last pass's correction (converged: ~1)
  std::vector<std::string> bodies;
  std::vector<MeasuredPair> pairs;  ///< pairs with both markers observed
};

/// Marker fit of the static frames: mean over frames of the per-frame RMS, and the largest
/// error of any marker in any frame (m).
struct StaticFit {
  double mean_rms_m = 0;
  double max_error_m = 0;
  std::string worst_marker;  ///< the marker of max_error_m
  /// Per observed model marker, its RMS error over the frames (m), largest first.
  std::vector<std::pair<std::string, double>> marker_rms_m;
};

struct ModelScalingResult {
  Model model;           ///< the scaled model with the placed markers
  ScaleFactors factors;  ///< per body (every body, 1 where unscaled)
  std::vector<MeasurementResult> measurements;
  double height_factor = 1;                ///< subject height / model stature (1 without a height)
  std::vector<std::string> height_bodies;  ///< bodies (with >= 1 axis) on the height factor
  std::vector<std::string> placed_markers;
  int passes = 0;            ///< scale passes made (factor updates)
  int placement_rounds = 0;  ///< placement rounds made
  double mass_kg = 0;        ///< total mass of the scaled model
  StaticFit before, after;   ///< IK of the static frames: input model, scaled and placed
};

/// Scales `model` to the trial (see the file comment). `setup` may be null (height-only
/// scaling). Throws InputError for an unknown marker or body in the setup (setup file:line), a
/// measurement with no pair observed in the trial, a height without a model stature, bad mass
/// or height; std::invalid_argument for a trial whose matrix does not match its names.
ModelScalingResult scaleModelToTrial(const Model& model, const StaticTrial& trial,
                                     const ScaleSetup* setup, const ModelScalingOptions& options);

/// IK of every frame of `trial` on `system` (warm start: the previous frame; frame 0 from the
/// default pose): the marker fit, and optionally the solved states.
StaticFit fitStaticFrames(const SomatoSystem& system, const StaticTrial& trial, const IkOptions& ik,
                          std::vector<SimTK::State>* states = nullptr);

}  // namespace somato
