// somato/core/motion/lab_frame.h -- the rotation from a motion-capture lab's axes to the
// model's (docs/motion-capture.md, section "Lab frames").
//
// Notation: L = the lab frame of a trial file (TRC, C3D points, force plates), M = the model
// frame (X anterior = forward, Y up, Z right; floor at Y = 0). R_ML takes lab vectors into
// the model frame: v_M = R_ML v_L. Labs differ in which axis points up (OpenSim's TRC files:
// +Y; most C3D labs: +Z) and in which way the subject walks. The axis language: one of "x",
// "y", "z", "+x", ..., "-z" for the lab axis that points up and the one that points forward
// (the direction the model's X is given); right is forward x up.
//
// Automatic detection compares the model's markers at its default pose (ground frame) with
// the same markers in the trial: the proper rotation of the best least-squares fit of the
// centred point sets (Kabsch, SVD), then snapped to the nearest signed axis permutation with
// determinant +1: up = the lab axis nearest to the fitted image of model Y, forward = the
// lab axis, of the two perpendicular to up, nearest to the fitted image of model X. Up is
// what matters (a subject standing, walking, lying); the subject's heading about up is free
// (the model's root joint takes it), so forward is only the nearest axis, and the decision
// says so when the subject faces between two lab axes.
#pragma once

#include <Eigen/Core>
#include <string>

namespace somato {

/// The unit lab axis named by `axis` ("x", "+x", "-x", ..., "-z"; case and blanks ignored).
/// Throws std::invalid_argument for another name.
Eigen::Vector3d labAxis(const std::string& axis);

/// R_ML (v_model = R_ML v_lab) from the lab axes that point up and forward: each one of
/// "x","y","z","+x",...,"-z". Model axes: X anterior (forward), Y up, Z right. The rows of
/// R_ML are forward, up and forward x up (lab vectors). Throws std::invalid_argument for
/// unknown/parallel axes.
Eigen::Matrix3d labRotationFromAxes(const std::string& up, const std::string& forward);

/// The result of detectLabFrame.
struct LabFrameDetection {
  Eigen::Matrix3d R_model_lab = Eigen::Matrix3d::Identity();  ///< the snapped R_ML
  std::string up, forward;                                    ///< lab axes, signed: "+z", "-y", ...
  /// Printable sentence, e.g. "lab frame: up = +z, forward = -y (detected from 18 points;
  /// fit angle to the nearest axes 7 deg: up tilted 2 deg, heading 6 deg)".
  std::string decision;
  double misfit_deg = 0;   ///< rotation angle between the Kabsch fit and R_model_lab (deg)
  double tilt_deg = 0;     ///< angle between the fitted image of model Y and the up axis (deg)
  double heading_deg = 0;  ///< angle about up between the fitted forward and `forward` (deg)
  int points = 0;          ///< points used (finite in both sets)
};

/// Automatic detection: the proper rotation snapped to signed axis permutations that best
/// maps the model's marker positions (default pose, ground frame, columns) onto the trial's
/// (same columns, lab frame; NaN columns in either are skipped). Kabsch on the centred point
/// sets, then the nearest signed permutation with det +1 for up, forward chosen from the
/// remaining axes. `source` (optional) is added to the decision after the number of points
/// (e.g. "walk.c3d frames 0..9") and names the input in errors. `fixed_up` (optional, an
/// axis name): up is given, only forward is detected. Throws InputError when fewer than 3
/// non-collinear usable points exist (or the spread of either set is below 1 mm), and
/// std::invalid_argument for sets of different sizes or a bad `fixed_up`.
LabFrameDetection detectLabFrame(const Eigen::Matrix3Xd& model_points_m,
                                 const Eigen::Matrix3Xd& lab_points_m,
                                 const std::string& source = "", const std::string& fixed_up = "");

/// detectLabFrame over a trial. `model_points_m`: 3 x n, the model's markers (default pose,
/// ground); `trial_xyz_m`: frames x 3n, the same markers per frame in the lab (m, NaN where
/// missing); `time_s`: the frames' times. Fits up to 10 frames spread over the trial's first
/// 2 s that show at least 3 of the markers (a gait cycle: the legs' and arms' swing averages
/// out of the fitted heading), each frame's points and the model's same markers centred on
/// their own centroid (a subject walking through the lab and markers missing in some frames
/// do not bias the fit). `source` names the trial; the decision adds the markers and frames
/// used. Throws as detectLabFrame, and InputError when no frame shows 3 markers.
LabFrameDetection detectLabFrameInTrial(const Eigen::Matrix3Xd& model_points_m,
                                        const Eigen::MatrixXd& trial_xyz_m,
                                        const Eigen::VectorXd& time_s, const std::string& source,
                                        const std::string& fixed_up = "");

/// The signed name of a unit axis vector ("+x", "-z"); "" if `v` is not one of the six.
std::string labAxisName(const Eigen::Vector3d& v);

}  // namespace somato
