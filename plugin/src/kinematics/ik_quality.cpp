#include <somato/plugin/kinematics/ik_quality.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace somato {

const char* toString(IkQualityIssue issue) {
  switch (issue) {
    case IkQualityIssue::MedianRms:
      return "median-rms";
    case IkQualityIssue::MarkerError:
      return "marker-error";
    case IkQualityIssue::MarkerMissing:
      return "marker-missing";
    case IkQualityIssue::MarkerNeverUsed:
      return "marker-never-used";
    case IkQualityIssue::DegenerateFrames:
      return "degenerate-frames";
    case IkQualityIssue::FailedFrames:
      return "failed-frames";
    case IkQualityIssue::NotConverged:
      return "not-converged";
  }
  return "?";
}

const IkMarkerQuality* IkQuality::findMarker(const std::string& name) const {
  for (const IkMarkerQuality& m : markers)
    if (m.name == name) return &m;
  return nullptr;
}

std::string formatFrameList(const std::vector<int>& frames, int max_items) {
  std::string out;
  int items = 0;
  for (size_t k = 0; k < frames.size();) {
    size_t e = k;
    while (e + 1 < frames.size() && frames[e + 1] == frames[e] + 1) ++e;
    if (items == max_items) {
      out += ", ...";
      break;
    }
    out += (items ? ", " : "") + std::to_string(frames[k]);
    if (e > k) out += "-" + std::to_string(frames[e]);
    ++items;
    k = e + 1;
  }
  return out;
}

namespace {

constexpr double kQualityNaN = std::numeric_limits<double>::quiet_NaN();

std::string qualityFormat(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, a);
  return buf;
}
/// "1.2 cm" (one decimal, m in).
std::string centimetres(double m) { return qualityFormat("%.1f cm", 100 * m); }
/// "frame 88 (time 0.88 s)".
std::string frameAt(int frame, const Eigen::VectorXd& time_s) {
  return "frame " + std::to_string(frame) + " (time " + qualityFormat("%.4g", time_s[frame]) +
         " s)";
}

}  // namespace

IkQuality assessIkQuality(const std::vector<std::string>& marker_names,
                          const std::vector<std::string>& coordinate_names,
                          const std::vector<IkFrameResult>& frames, const Eigen::VectorXd& time_s,
                          const IkQualityOptions& options) {
  if (static_cast<Eigen::Index>(frames.size()) != time_s.size())
    throw std::invalid_argument("assessIkQuality: " + std::to_string(frames.size()) +
                                " frames but " + std::to_string(time_s.size()) + " times");
  const int nm = static_cast<int>(marker_names.size());
  IkQuality q;
  q.options = options;
  q.frames = static_cast<int>(frames.size());
  q.median_rms_m = q.p95_rms_m = q.max_rms_m = q.max_error_m = kQualityNaN;
  for (int i = 0; i < nm; ++i) {
    if (marker_names[i].empty()) continue;
    IkMarkerQuality m;
    m.name = marker_names[i];
    const auto lab = options.trial_labels.find(m.name);
    m.label = lab != options.trial_labels.end() && lab->second != m.name
                  ? lab->second + " (" + m.name + ")"
                  : m.name;
    const auto it = options.max_marker_errors_m.find(m.name);
    m.expected_max_m =
        it != options.max_marker_errors_m.end() ? it->second : options.default_max_marker_error_m;
    q.markers.push_back(m);
  }
  std::vector<double> rms, sum_sq(q.markers.size(), 0.0);
  std::vector<int> limit_frames(coordinate_names.size(), 0),
      limit_first(coordinate_names.size(), -1);
  // Failed frames by kind: degenerate, then per status code.
  std::vector<int> degenerate, not_converged;
  std::map<StatusCode, std::vector<int>> failed_by_code;
  for (int f = 0; f < q.frames; ++f) {
    const IkFrameResult& r = frames[f];
    if (ikFrameFailed(r.status.code)) {
      q.failed_frames.push_back(f);
      (r.degenerate ? degenerate : failed_by_code[r.status.code]).push_back(f);
      continue;
    }
    ++q.solved;
    if (r.status.code != StatusCode::Ok) ++q.with_status;
    if (r.status.code == StatusCode::IterationLimit) not_converged.push_back(f);
    if (r.marker_errors_m.size() != nm)
      throw std::invalid_argument("assessIkQuality: frame " + std::to_string(f) + " has " +
                                  std::to_string(r.marker_errors_m.size()) +
                                  " marker errors, expected " + std::to_string(nm));
    if (std::isfinite(r.rms_error_m)) {
      rms.push_back(r.rms_error_m);
      if (!(r.rms_error_m <= q.max_rms_m)) {
        q.max_rms_m = r.rms_error_m;
        q.max_rms_frame = f;
      }
    }
    bool missing = false;
    for (int i = 0, k = 0; i < nm; ++i) {
      if (marker_names[i].empty()) continue;
      IkMarkerQuality& m = q.markers[k];
      const double e = r.marker_errors_m[i];
      if (std::isfinite(e)) {
        ++m.frames_used;
        sum_sq[k] += e * e;
        if (!(e <= m.max_m) || m.max_frame < 0) {
          m.max_m = e;
          m.max_frame = f;
        }
        if (e > m.expected_max_m) ++m.frames_above;
        if (!(e <= q.max_error_m)) {
          q.max_error_m = e;
          q.max_error_marker = m.label;
          q.max_error_frame = f;
        }
      } else {
        m.missing_frames.push_back(f);
        missing = true;
      }
      ++k;
    }
    if (missing) q.frames_with_missing.push_back(f);
    for (int c : r.limited_coordinates) {
      if (c < 0 || c >= static_cast<int>(coordinate_names.size()))
        throw std::invalid_argument("assessIkQuality: frame " + std::to_string(f) +
                                    ": coordinate index " + std::to_string(c) + " out of range");
      if (limit_frames[c]++ == 0) limit_first[c] = f;
    }
  }
  for (size_t k = 0; k < q.markers.size(); ++k) {
    IkMarkerQuality& m = q.markers[k];
    m.rms_m = m.frames_used ? std::sqrt(sum_sq[k] / m.frames_used) : kQualityNaN;
    if (!m.frames_used) m.max_m = kQualityNaN;
  }
  if (!rms.empty()) {
    std::sort(rms.begin(), rms.end());
    const size_t n = rms.size();
    q.median_rms_m = n % 2 ? rms[n / 2] : 0.5 * (rms[n / 2 - 1] + rms[n / 2]);
    const size_t rank = static_cast<size_t>(std::ceil(0.95 * static_cast<double>(n)));
    q.p95_rms_m = rms[std::max<size_t>(rank, 1) - 1];
  }
  for (size_t c = 0; c < coordinate_names.size(); ++c)
    if (limit_frames[c] > 0)
      q.limits.push_back({coordinate_names[c], limit_frames[c], limit_first[c]});
  std::stable_sort(q.limits.begin(), q.limits.end(),
                   [](const IkCoordinateAtLimit& a, const IkCoordinateAtLimit& b) {
                     return a.frames > b.frames;
                   });

  // Warnings.
  auto warn = [&](IkQualityIssue issue, const std::string& marker, int frame, std::string text) {
    q.warnings.push_back({issue, marker, frame, frame >= 0 ? time_s[frame] : 0.0, std::move(text)});
  };
  const std::string of_frames = " of " + std::to_string(q.frames) + " frames";
  if (!degenerate.empty()) {
    const int f = degenerate[0];
    warn(IkQualityIssue::DegenerateFrames, "", f,
         std::to_string(degenerate.size()) + of_frames +
             " failed, their markers all at one point (frames " + formatFrameList(degenerate) +
             "); " + frameAt(f, time_s) + ": " + frames[f].status.message);
  }
  for (const auto& [code, list] : failed_by_code) {
    const int f = list[0];
    warn(IkQualityIssue::FailedFrames, "", f,
         std::to_string(list.size()) + of_frames + " failed (" + toString(code) + "; frames " +
             formatFrameList(list) + "); " + frameAt(f, time_s) + ": " + frames[f].status.message);
  }
  if (!not_converged.empty()) {
    const int f = not_converged[0];
    warn(IkQualityIssue::NotConverged, "", f,
         std::to_string(not_converged.size()) + " of " + std::to_string(q.solved) +
             " solved frames hit the iteration limit (frames " + formatFrameList(not_converged) +
             "; first at " + frameAt(f, time_s) + ")");
  }
  if (std::isfinite(q.median_rms_m) && q.median_rms_m > options.max_median_rms_m)
    warn(IkQualityIssue::MedianRms, "", q.max_rms_frame,
         "median marker RMS " + centimetres(q.median_rms_m) + " over " +
             std::to_string(rms.size()) + " solved frames exceeds " +
             centimetres(options.max_median_rms_m) + " (largest " + centimetres(q.max_rms_m) +
             " at " + frameAt(q.max_rms_frame, time_s) + ")");
  for (const IkMarkerQuality& m : q.markers)
    if (m.frames_above > 0)
      warn(IkQualityIssue::MarkerError, m.name, m.max_frame,
           "marker " + m.label + ": error up to " + centimetres(m.max_m) + " at " +
               frameAt(m.max_frame, time_s) + ", above its expected " +
               centimetres(m.expected_max_m) + " in " + std::to_string(m.frames_above) + " of " +
               std::to_string(m.frames_used) + " frames (RMS " + centimetres(m.rms_m) + ")");
  for (const IkMarkerQuality& m : q.markers) {
    if (m.missing_frames.empty()) continue;
    const int f = m.missing_frames[0];
    if (m.frames_used == 0)
      warn(IkQualityIssue::MarkerNeverUsed, m.name, f,
           "marker " + m.label + ": missing in every one of the " + std::to_string(q.solved) +
               " solved frames");
    else
      warn(IkQualityIssue::MarkerMissing, m.name, f,
           "marker " + m.label + ": missing in " + std::to_string(m.missing_frames.size()) +
               " of " + std::to_string(q.solved) + " solved frames (" +
               formatFrameList(m.missing_frames) + "; first at " + frameAt(f, time_s) + ")");
  }
  return q;
}

IkQuality assessIkQuality(const MarkerIk& ik, const std::vector<IkFrameResult>& frames,
                          const Eigen::VectorXd& time_s, const IkQualityOptions& options) {
  return assessIkQuality(ik.fittedMarkerNames(), ik.system().topology().coordinate_names, frames,
                         time_s, options);
}

std::string formatIkQuality(const IkQuality& q, const std::string& title) {
  std::ostringstream out;
  auto mm = [](double m) { return std::isfinite(m) ? qualityFormat("%.2f", 1e3 * m) : "-"; };
  out << title << "\n\n";
  out << "frames: " << q.frames << " (solved " << q.solved << ", failed " << q.failed_frames.size()
      << ", solved with a status warning " << q.with_status << ")\n";
  if (!q.failed_frames.empty())
    out << "failed frames: " << formatFrameList(q.failed_frames) << "\n";
  out << "per-frame marker RMS over the solved frames (mm): median " << mm(q.median_rms_m)
      << ", 95th percentile " << mm(q.p95_rms_m) << ", max " << mm(q.max_rms_m);
  if (q.max_rms_frame >= 0) out << " (frame " << q.max_rms_frame << ")";
  out << "\nlargest marker error (mm): " << mm(q.max_error_m);
  if (q.max_error_frame >= 0)
    out << " (" << q.max_error_marker << ", frame " << q.max_error_frame << ")";
  out << "\nframes with missing markers: " << q.frames_with_missing.size();
  if (!q.frames_with_missing.empty()) out << " (" << formatFrameList(q.frames_with_missing) << ")";
  out << "\nthresholds: median RMS " << mm(q.options.max_median_rms_m)
      << " mm; marker error: its expected value (default "
      << mm(q.options.default_max_marker_error_m) << " mm)";
  out << "\n\nmarkers (e = |model - observed| over the solved frames where the marker was used; "
         "mm):\n";
  char line[256];
  std::snprintf(line, sizeof line, "%-24s %6s %8s %9s %9s %9s %9s %7s\n", "marker", "used",
                "missing", "rms", "max", "max_frame", "expected", "above");
  out << line;
  for (const IkMarkerQuality& m : q.markers) {
    std::snprintf(line, sizeof line, "%-24s %6d %8d %9s %9s %9d %9s %7d\n", m.label.c_str(),
                  m.frames_used, static_cast<int>(m.missing_frames.size()), mm(m.rms_m).c_str(),
                  mm(m.max_m).c_str(), m.max_frame, mm(m.expected_max_m).c_str(), m.frames_above);
    out << line;
  }
  out << "\ncoordinates on a range limit: " << q.limits.size() << "\n";
  for (const IkCoordinateAtLimit& c : q.limits)
    out << "  " << c.coordinate << ": " << c.frames << " frames (first " << c.first_frame << ")\n";
  out << "\nwarnings: " << q.warnings.size() << "\n";
  for (const IkQualityWarning& w : q.warnings)
    out << "  [" << toString(w.issue) << "] " << w.message << "\n";
  out << "\nverdict: "
      << (q.acceptable() ? "acceptable"
                         : "NOT acceptable (" + std::to_string(q.warnings.size()) +
                               (q.warnings.size() == 1 ? " warning)" : " warnings)"))
      << "\n";
  return out.str();
}

}  // namespace somato
