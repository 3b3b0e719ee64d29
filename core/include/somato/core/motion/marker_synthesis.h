// somato/core/motion/marker_synthesis.h -- motion-capture markers synthesised from a motion of a
// model: the model's markers by forward kinematics, in a lab frame, with seeded Gaussian noise
// and occlusion gaps, as TRC and C3D files would hold them (docs/default-motion.md).
//
// Notation: M = model frame (X anterior, Y up, Z right), L = lab frame; v_L = R_LM v_M (the
// lab origin is the model's). Default: a Z-up lab with X forward, R_LM = labRotationFromAxes(
// "+z", "+x")^T, so (x, y, z)_M -> (x, -z, y)_L. Noise: every coordinate of every marker in
// every frame gets an independent N(0, sigma^2) with sigma = noise_rms_m / sqrt(3), so that the
// RMS of the 3-D displacement is noise_rms_m; normal deviates by Box-Muller from std::mt19937
// (whose sequence the C++ standard fixes), so a seed gives the same file on every platform.
// Gaps: a label missing (NaN) in round(duration_s x rate) frames from the frame nearest to
// start_s.
#pragma once

#include <somato/core/model/model.h>
#include <somato/core/model/topology.h>
#include <somato/core/motion/c3d.h>
#include <somato/core/motion/synthetic_motion.h>  // SampledMotion
#include <somato/core/motion/trc.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace somato {

/// One occlusion: `label` missing from the frame nearest to start_s for duration_s.
struct MarkerGap {
  std::string label;
  double start_s = 0;
  double duration_s = 0;
};

/// Options of synthesizeMarkers.
struct MarkerSynthesisOptions {
  double noise_rms_m = 1e-3;  ///< RMS of the 3-D noise displacement (m, >= 0)
  std::uint32_t seed = 1;     ///< std::mt19937 seed
  std::vector<MarkerGap> gaps;
  Eigen::Matrix3d R_LM;  ///< lab axes from model axes; default: Z-up lab, X forward
  MarkerSynthesisOptions();
};

/// Synthesised marker trajectories.
struct SynthesizedMarkers {
  std::vector<std::string> labels;  ///< file labels, one per marker
  Eigen::VectorXd time_s;           ///< frames (the motion's times)
  double rate_Hz = 0;               ///< frames per second (from the motion's first two times)
  /// frames x 3*nlabels: x, y, z of each label in the lab frame (m), noise added; NaN in gaps.
  Eigen::MatrixXd positions_m;
  /// frames x 3*nlabels: the noise added (m), 0 in gaps.
  Eigen::MatrixXd noise_m;
  /// Per gap: label index, first frame, number of frames.
  std::vector<std::array<int, 3>> gap_frames;
};

/// The markers `labels` (pairs of file label and model marker name) of `motion` (coordinates
/// of `model`, topology = buildTopology(model), at least 2 frames on a uniform grid). Throws
/// std::invalid_argument for a model marker the model lacks, a gap label not among the
/// labels or a gap outside the motion, noise_rms_m < 0 or a motion of fewer than 2 frames.
SynthesizedMarkers synthesizeMarkers(const Model& model, const Topology& topology,
                                     const SampledMotion& motion,
                                     const std::vector<std::pair<std::string, std::string>>& labels,
                                     const MarkerSynthesisOptions& options);

/// The markers as an OpenSim TRC file in millimetres (gaps as empty fields when written).
TrcFile markersToTrc(const SynthesizedMarkers& markers, const std::string& name);
/// The markers as a C3D file (for writeC3d) in millimetres, float storage, no analog channels;
/// gaps are invalid points (residual word -1), other points have residual 0.
C3dFile markersToC3d(const SynthesizedMarkers& markers);

}  // namespace somato
