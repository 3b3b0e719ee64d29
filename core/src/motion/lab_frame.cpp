// Lab frames (somato/core/motion/lab_frame.h).
#include <somato/core/motion/lab_frame.h>

#include <somato/core/io/text.h>
#include <somato/core/model/diagnostics.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace somato {

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;
constexpr int kDetectionFrames = 10;      // frames detectLabFrameInTrial fits at most
constexpr double kDetectionSpan_s = 2.0;  // ... spread over the trial's first 2 s

// Angle between unit vectors a and b (deg), robust near 0 and 180.
double angleBetweenDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * kDegPerRad;
}

// The signed unit axis nearest to v among those not parallel to `exclude` (zero: all).
Eigen::Vector3d nearestAxis(const Eigen::Vector3d& v, const Eigen::Vector3d& exclude) {
  int best = -1;
  for (int i = 0; i < 3; ++i)
    if (exclude[i] == 0 && (best < 0 || std::abs(v[i]) > std::abs(v[best]))) best = i;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  a[best] = v[best] < 0 ? -1 : 1;
  return a;
}

// R_ML from unit lab vectors up and forward (perpendicular): rows forward, up, forward x up.
Eigen::Matrix3d rotationFromAxisVectors(const Eigen::Vector3d& up, const Eigen::Vector3d& fwd) {
  Eigen::Matrix3d R;
  R.row(0) = fwd.transpose();
  R.row(1) = up.transpose();
  R.row(2) = fwd.cross(up).transpose();
  return R;
}

// "7.3": one decimal, for the decision sentence.
std::string degText(double deg) { return text::significantNumber(std::round(deg * 10) / 10, 4); }

// The centred points' spread: singular values of the 3 x n matrix (descending).
Eigen::Vector3d spread(const Eigen::Matrix3Xd& centred) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(centred * centred.transpose(),
                                                    Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);  // ascending
  return Eigen::Vector3d(std::sqrt(ev[2]), std::sqrt(ev[1]), std::sqrt(ev[0]));
}

}  // namespace

Eigen::Vector3d labAxis(const std::string& axis_in) {
  std::string a;
  for (char c : text::lower(axis_in))
    if (c != ' ' && c != '\t') a += c;
  double sign = 1;
  std::string letter = a;
  if (!a.empty() && (a[0] == '+' || a[0] == '-')) {
    sign = a[0] == '-' ? -1 : 1;
    letter = a.substr(1);
  }
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  if (letter == "x")
    v.x() = sign;
  else if (letter == "y")
    v.y() = sign;
  else if (letter == "z")
    v.z() = sign;
  else
    throw std::invalid_argument("'" + axis_in +
                                "' is not a lab axis (one of x, y, z, +x, +y, +z, -x, -y, -z)");
  return v;
}

std::string labAxisName(const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i)
    for (double s : {1.0, -1.0}) {
      Eigen::Vector3d a = Eigen::Vector3d::Zero();
      a[i] = s;
      if (v == a) return std::string(s > 0 ? "+" : "-") + "xyz"[i];
    }
  return "";
}

Eigen::Matrix3d labRotationFromAxes(const std::string& up, const std::string& forward) {
  const Eigen::Vector3d u = labAxis(up), f = labAxis(forward);
  if (u.cwiseAbs() == f.cwiseAbs())
    throw std::invalid_argument("lab axes up = '" + up + "' and forward = '" + forward +
                                "' are parallel (they must be two different axes)");
  return rotationFromAxisVectors(u, f);
}

LabFrameDetection detectLabFrame(const Eigen::Matrix3Xd& model_points_m,
                                 const Eigen::Matrix3Xd& lab_points_m, const std::string& source,
                                 const std::string& fixed_up) {
  if (model_points_m.cols() != lab_points_m.cols())
    throw std::invalid_argument("detectLabFrame: " + std::to_string(model_points_m.cols()) +
                                " model points but " + std::to_string(lab_points_m.cols()) +
                                " lab points");
  const Eigen::Vector3d given_up = fixed_up.empty() ? Eigen::Vector3d::Zero() : labAxis(fixed_up);
  std::vector<Eigen::Index> use;
  for (Eigen::Index k = 0; k < lab_points_m.cols(); ++k)
    if (model_points_m.col(k).allFinite() && lab_points_m.col(k).allFinite()) use.push_back(k);
  const int n = static_cast<int>(use.size());
  const std::string where = source.empty() ? "" : ", " + source;
  auto fail = [&](const std::string& why) {
    throw InputError({{source, 0, "lab frame", "",
                       "cannot detect the lab frame: " + why +
                           "; give the lab's up and forward axes explicitly"}});
  };
  if (n < 3)
    fail(std::to_string(n) + " usable point" + (n == 1 ? "" : "s") +
         " (present in the model and the trial), at least 3 needed");
  Eigen::Matrix3Xd A(3, n), B(3, n);
  for (int k = 0; k < n; ++k) {
    A.col(k) = model_points_m.col(use[k]);
    B.col(k) = lab_points_m.col(use[k]);
  }
  A.colwise() -= A.rowwise().mean();
  B.colwise() -= B.rowwise().mean();
  for (const Eigen::Matrix3Xd* P : {&A, &B}) {
    const Eigen::Vector3d s = spread(*P);
    // rms distance from the centroid below 1 mm, or a line (second direction < 1 %).
    if (s[0] < 1e-3 * std::sqrt(double(n)) || s[1] < 1e-2 * s[0])
      fail("the " + std::to_string(n) + " usable points of the " + (P == &A ? "model" : "trial") +
           " are collinear or coincide");
  }
  // Kabsch: R maximising trace(R H), H = sum l m^T (v_M ~ R v_L).
  const Eigen::Matrix3d H = B * A.transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R_fit = svd.matrixV() * D * svd.matrixU().transpose();

  LabFrameDetection d;
  d.points = n;
  const Eigen::Vector3d up_fit = R_fit.row(1).transpose();   // R^T e_y: lab vector of model up
  const Eigen::Vector3d fwd_fit = R_fit.row(0).transpose();  // R^T e_x: model forward
  const Eigen::Vector3d up =
      fixed_up.empty() ? nearestAxis(up_fit, Eigen::Vector3d::Zero()) : given_up;
  Eigen::Vector3d fwd_h = fwd_fit - fwd_fit.dot(up) * up;  // forward in the horizontal plane
  const Eigen::Vector3d fwd = nearestAxis(fwd_h, up.cwiseAbs());
  d.R_model_lab = rotationFromAxisVectors(up, fwd);
  d.up = labAxisName(up);
  d.forward = labAxisName(fwd);
  d.tilt_deg = angleBetweenDeg(up_fit, up);
  if (fwd_h.norm() > 1e-12) fwd_h.normalize();
  d.heading_deg = angleBetweenDeg(fwd_h, fwd);
  const Eigen::Matrix3d dR = d.R_model_lab * R_fit.transpose();
  d.misfit_deg = std::acos(std::clamp((dR.trace() - 1) / 2, -1.0, 1.0)) * kDegPerRad;

  d.decision = "lab frame: up = " + d.up + (fixed_up.empty() ? "" : " (given)") +
               ", forward = " + d.forward + " (detected from " + std::to_string(n) + " points" +
               where + "; fit angle to the nearest axes " + degText(d.misfit_deg) +
               " deg: up tilted " + degText(d.tilt_deg) + " deg, heading " +
               degText(d.heading_deg) + " deg)";
  if (d.heading_deg > 30) {
    // The other horizontal axis the subject faces towards.
    const Eigen::Vector3d side = up.cross(fwd);  // the third axis, up to sign
    const Eigen::Vector3d other = fwd_h.dot(side) < 0 ? Eigen::Vector3d(-side) : side;
    d.decision += "; the subject faces between lab " + d.forward + " and " + labAxisName(other) +
                  " (forward = the nearer; the heading is free, the model's root takes it)";
  }
  if (fixed_up.empty() && d.tilt_deg > 25)
    d.decision += "; up is uncertain (tilted " + degText(d.tilt_deg) +
                  " deg from the nearest axis): check the trial or give the axes";
  return d;
}

LabFrameDetection detectLabFrameInTrial(const Eigen::Matrix3Xd& model_points_m,
                                        const Eigen::MatrixXd& trial_xyz_m,
                                        const Eigen::VectorXd& time_s, const std::string& source,
                                        const std::string& fixed_up) {
  const Eigen::Index n = model_points_m.cols();
  const Eigen::Index nframes = trial_xyz_m.rows();
  if (trial_xyz_m.cols() != 3 * n || time_s.size() != nframes)
    throw std::invalid_argument("detectLabFrameInTrial: sizes of points (" + std::to_string(n) +
                                "), trial columns (" + std::to_string(trial_xyz_m.cols()) +
                                ") and times (" + std::to_string(time_s.size()) + ") disagree");
  std::vector<Eigen::Index> candidates;  // frames with >= 3 markers in the first 2 s
  for (Eigen::Index f = 0; f < nframes && time_s[f] - time_s[0] <= kDetectionSpan_s; ++f) {
    int valid = 0;
    for (Eigen::Index j = 0; j < n; ++j)
      valid += trial_xyz_m.block<1, 3>(f, 3 * j).allFinite() && model_points_m.col(j).allFinite();
    if (valid >= 3) candidates.push_back(f);
  }
  if (candidates.empty())
    throw InputError(
        {{source, 0, "lab frame", "",
          "cannot detect the lab frame: no frame in the first " +
              text::shortestNumber(kDetectionSpan_s) + " s shows 3 of the " + std::to_string(n) +
              " markers; give the lab's up and forward axes explicitly"}});
  const Eigen::Index nc = static_cast<Eigen::Index>(candidates.size());
  std::vector<Eigen::Index> frames;
  for (Eigen::Index i = 0; i < std::min<Eigen::Index>(nc, kDetectionFrames); ++i)
    frames.push_back(
        candidates[nc <= kDetectionFrames ? i : (i * (nc - 1)) / (kDetectionFrames - 1)]);
  Eigen::Matrix3Xd model_stack(3, n * frames.size()), lab_stack(3, n * frames.size());
  Eigen::Index cols = 0;
  for (Eigen::Index f : frames) {
    const Eigen::Index start = cols;
    for (Eigen::Index j = 0; j < n; ++j) {
      const Eigen::Vector3d p = trial_xyz_m.block<1, 3>(f, 3 * j).transpose();
      if (!p.allFinite() || !model_points_m.col(j).allFinite()) continue;
      model_stack.col(cols) = model_points_m.col(j);
      lab_stack.col(cols++) = p;
    }
    for (Eigen::Matrix3Xd* P : {&model_stack, &lab_stack}) {
      auto block = P->middleCols(start, cols - start);
      const Eigen::Vector3d centroid = block.rowwise().mean();
      block.colwise() -= centroid;
    }
  }
  model_stack.conservativeResize(3, cols);
  lab_stack.conservativeResize(3, cols);
  return detectLabFrame(model_stack, lab_stack,
                        source + ": " + std::to_string(n) + " markers, " +
                            std::to_string(frames.size()) + " frames in " +
                            std::to_string(frames.front()) + ".." + std::to_string(frames.back()),
                        fixed_up);
}

}  // namespace somato
