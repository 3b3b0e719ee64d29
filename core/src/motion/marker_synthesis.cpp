// Markers synthesised from a motion (somato/core/motion/marker_synthesis.h).
#include <somato/core/motion/lab_frame.h>
#include <somato/core/motion/marker_synthesis.h>
#include <somato/core/motion/retarget.h>  // linkPoses: forward kinematics of the link frames

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace somato {

MarkerSynthesisOptions::MarkerSynthesisOptions()
    : R_LM(labRotationFromAxes("+z", "+x").transpose()) {}

namespace {

/// Standard normal deviates by Box-Muller from a std::mt19937 (reproducible everywhere,
/// unlike std::normal_distribution, whose algorithm the standard leaves open).
class MarkerNoise {
 public:
  explicit MarkerNoise(std::uint32_t seed) : gen_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = (gen_() + 0.5) / 4294967296.0, u2 = (gen_() + 0.5) / 4294967296.0;
    const double r = std::sqrt(-2 * std::log(u1)), a = 2 * M_PI * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  std::mt19937 gen_;
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace

SynthesizedMarkers synthesizeMarkers(const Model& model, const Topology& topology,
                                     const SampledMotion& motion,
                                     const std::vector<std::pair<std::string, std::string>>& labels,
                                     const MarkerSynthesisOptions& options) {
  const int frames = static_cast<int>(motion.time_s.size());
  if (frames < 2) throw std::invalid_argument("marker synthesis: the motion needs 2 frames");
  if (!(options.noise_rms_m >= 0))
    throw std::invalid_argument("marker synthesis: the noise RMS must be >= 0");
  SynthesizedMarkers out;
  out.time_s = motion.time_s;
  out.rate_Hz = 1.0 / (motion.time_s[1] - motion.time_s[0]);
  const int n = static_cast<int>(labels.size());
  std::vector<int> link(n);
  std::vector<Vec3> p_LM(n);
  for (int i = 0; i < n; ++i) {
    out.labels.push_back(labels[i].first);
    const int m = model.findMarker(labels[i].second);
    if (m < 0)
      throw std::invalid_argument("marker synthesis: the model has no marker '" + labels[i].second +
                                  "' (label '" + labels[i].first + "')");
    link[i] = topology.findLink(model.markers[m].body);
    p_LM[i] = model.markers[m].position_m;
  }
  out.positions_m.resize(frames, 3 * n);
  out.noise_m.resize(frames, 3 * n);
  MarkerNoise normal(options.seed);
  const double sigma = options.noise_rms_m / std::sqrt(3.0);
  std::vector<Eigen::Matrix3d> R_GL;
  std::vector<Eigen::Vector3d> p_GL;
  for (int f = 0; f < frames; ++f) {
    linkPoses(topology, motion.coordinates.row(f).transpose(), R_GL, p_GL);
    for (int i = 0; i < n; ++i) {
      const Vec3 p_M = link[i] < 0 ? p_LM[i] : Vec3(p_GL[link[i]] + R_GL[link[i]] * p_LM[i]);
      const Vec3 e(sigma * normal(), sigma * normal(), sigma * normal());
      out.noise_m.block<1, 3>(f, 3 * i) = e.transpose();
      out.positions_m.block<1, 3>(f, 3 * i) = (options.R_LM * p_M + e).transpose();
    }
  }
  for (const MarkerGap& g : options.gaps) {
    int i = 0;
    while (i < n && out.labels[i] != g.label) ++i;
    if (i == n)
      throw std::invalid_argument("marker synthesis: gap of '" + g.label +
                                  "', which is not among the labels");
    const int first = static_cast<int>(std::lround((g.start_s - out.time_s[0]) * out.rate_Hz));
    const int count = static_cast<int>(std::lround(g.duration_s * out.rate_Hz));
    if (first < 0 || count < 1 || first + count > frames)
      throw std::invalid_argument("marker synthesis: the gap of '" + g.label +
                                  "' is not inside the motion");
    out.positions_m.block(first, 3 * i, count, 3)
        .setConstant(std::numeric_limits<double>::quiet_NaN());
    out.noise_m.block(first, 3 * i, count, 3).setZero();
    out.gap_frames.push_back({i, first, count});
  }
  return out;
}

TrcFile markersToTrc(const SynthesizedMarkers& markers, const std::string& name) {
  TrcFile trc;
  trc.name = name;
  trc.data_rate_Hz = trc.camera_rate_Hz = trc.orig_data_rate_Hz = markers.rate_Hz;
  trc.units = "mm";
  trc.unit_to_m = 1e-3;
  trc.marker_names = markers.labels;
  const int frames = static_cast<int>(markers.time_s.size());
  trc.orig_num_frames = frames;
  trc.frame_numbers = Eigen::VectorXi::LinSpaced(frames, 1, frames);
  trc.time_s = markers.time_s;
  trc.positions = markers.positions_m * 1e3;
  return trc;
}

C3dFile markersToC3d(const SynthesizedMarkers& markers) {
  C3dFile c3d;
  c3d.point_labels = markers.labels;
  c3d.point_units = "mm";
  c3d.point_to_m = 1e-3;
  c3d.point_rate_Hz = markers.rate_Hz;
  c3d.first_frame = 1;
  c3d.frames = static_cast<int>(markers.time_s.size());
  c3d.float_storage = true;
  c3d.point_scale = -1;
  c3d.points = markers.positions_m * 1e3;
  return c3d;
}

}  // namespace somato
