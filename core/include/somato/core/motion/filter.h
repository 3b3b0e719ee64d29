// somato/core/motion/filter.h -- smoothing and differentiation of motions for inverse dynamics.
//
// Pipeline (filterMotion): pose coordinates at possibly irregular time stamps
//   1. resample onto a uniform grid (natural cubic spline per channel) if the stamps are
//      irregular (or a rate is requested);
//   2. zero-lag low-pass: 4th-order Butterworth run forward then backward (so the response
//      is |H|^2: -6.02 dB at the cut-off, zero phase), default cut-off 6 Hz (OpenSim's habit);
//      edges padded by odd reflection and the filter started in its steady state;
//   3. first and second time derivatives by 5-point central differences (one-sided 5-point
//      stencils at the two frames of each end): exact for polynomials of degree <= 4.
// Rotations of ball and free joints are filtered as unit quaternions, never as Euler angles:
// the rotation vectors are turned into quaternions, signs are made continuous
// (q_k . q_{k-1} >= 0), the four components are filtered and renormalised, and the angular
// velocity and acceleration (the Ball/Free generalized speeds w_FM, expressed in F) are
//   w = 2 vec(qdot (x) conj(q)),   wdot = 2 vec(qddot (x) conj(q))
// (for a unit quaternion vec(qdot (x) conj(qdot)) is zero, so wdot has no extra term). This
// is singularity-free at every angle and equals J_left(r) rdot of the rotation-vector
// parametrisation (model.h angularVelocityFromRotationVectorRate). See
// docs/inverse-dynamics.md.
#pragma once

#include <somato/core/model/topology.h>

#include <Eigen/Core>

namespace somato {

/// Options of filterMotion.
struct MotionFilterOptions {
  /// Cut-off frequency of the zero-lag Butterworth low-pass (Hz); <= 0 disables filtering
  /// (differentiation only). Must be below the Nyquist frequency of the (resampled) grid.
  double cutoff_Hz = 6.0;
  /// Rate of the uniform output grid (Hz). 0: keep uniform input as it is and resample
  /// irregular input at 1 / (median time step).
  double resample_rate_Hz = 0.0;
};

/// A smoothed motion on a uniform grid.
struct FilteredMotion {
  Eigen::VectorXd time_s;         ///< nframes, uniform
  Eigen::MatrixXd coordinates;    ///< nframes x ncoord pose coordinates (rad, m)
  Eigen::MatrixXd speeds;         ///< nframes x ndof generalized speeds u (rad/s, m/s)
  Eigen::MatrixXd accelerations;  ///< nframes x ndof udot (rad/s^2, m/s^2)
  bool resampled = false;         ///< true if the input grid was replaced
};

/// True if the time stamps (size >= 2, increasing) are uniform to 1e-9 relative.
bool isUniformGrid(const Eigen::VectorXd& time_s);

/// Natural cubic spline through (time_s[k], values.row(k)) for every column, evaluated at
/// new_time_s (inside [time_s[0], time_s[end]]). time_s: n >= 2, strictly increasing.
/// Returns new_time_s.size() x values.cols(). Throws std::invalid_argument on bad sizes or
/// times outside the range.
Eigen::MatrixXd resampleCubic(const Eigen::VectorXd& time_s, const Eigen::MatrixXd& values,
                              const Eigen::VectorXd& new_time_s);

/// Filters every column of `columns` (frames x channels, uniform sampling at
/// sample_rate_Hz) in place with the zero-lag 4th-order Butterworth low-pass of cut-off
/// cutoff_Hz. Throws std::invalid_argument if cutoff_Hz is not in (0, sample_rate_Hz / 2)
/// or there are fewer than 2 frames.
void lowPassZeroLag(Eigen::Ref<Eigen::MatrixXd> columns, double sample_rate_Hz, double cutoff_Hz);

/// First and second derivatives of uniformly sampled columns (frames x channels, step dt_s
/// seconds) by 5-point stencils; writes first (units/s) and second (units/s^2), resized.
/// Throws std::invalid_argument with fewer than 5 frames or dt_s <= 0.
void differentiateUniform(const Eigen::MatrixXd& x, double dt_s, Eigen::MatrixXd& first,
                          Eigen::MatrixXd& second);

/// The whole pipeline on one motion: time_s (n, strictly increasing), coordinates
/// (n x Topology::ncoord, as poseCoordinatesFromTable gives). Throws std::invalid_argument
/// naming the problem (fewer than 5 frames, bad cut-off, size mismatch).
FilteredMotion filterMotion(const Topology& topology, const Eigen::VectorXd& time_s,
                            const Eigen::MatrixXd& coordinates,
                            const MotionFilterOptions& options = {});

}  // namespace somato
