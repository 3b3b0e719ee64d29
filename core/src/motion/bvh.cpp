// BVH reader and forward kinematics (somato/core/motion/bvh.h).
#include <somato/core/io/files.h>
#include <somato/core/motion/bvh.h>

#include <somato/core/io/table.h>  // parseDouble

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace somato {

namespace {

// A channel value beyond this (degrees, or the file's length unit) is corrupt data
// (docs/motion-capture.md, "Plausibility checks").
constexpr double kMaxPlausibleChannel = 1e7;


/// Whitespace tokens with their 1-based line numbers.
struct Tokens {
  std::vector<std::string> text;
  std::vector<int> line;
  std::size_t i = 0;
  bool done() const { return i >= text.size(); }
};

Tokens tokenize(const std::string& s, std::size_t begin, std::size_t end, int first_line) {
  Tokens t;
  int line = first_line;
  std::size_t i = begin;
  while (i < end) {
    const char c = s[i];
    if (c == '\n') {
      ++line;
      ++i;
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else {
      std::size_t j = i;
      while (j < end && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
      t.text.push_back(s.substr(i, j - i));
      t.line.push_back(line);
      i = j;
    }
  }
  return t;
}

bool channelFromName(const std::string& n, BvhChannel& c) {
  if (n == "Xposition")
    c = BvhChannel::Xposition;
  else if (n == "Yposition")
    c = BvhChannel::Yposition;
  else if (n == "Zposition")
    c = BvhChannel::Zposition;
  else if (n == "Xrotation")
    c = BvhChannel::Xrotation;
  else if (n == "Yrotation")
    c = BvhChannel::Yrotation;
  else if (n == "Zrotation")
    c = BvhChannel::Zrotation;
  else
    return false;
  return true;
}

}  // namespace

int BvhFile::findJoint(const std::string& name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

BvhFile parseBvh(const std::string& text, const std::string& file) {
  auto fail = [&](int line, const std::string& element, const std::string& msg) {
    throw InputError({{file, line, element, "", msg}});
  };
  BvhFile out;
  out.path = file;
  // MOTION: the first line that is exactly "MOTION" (blanks aside).
  std::size_t motion_at = std::string::npos;
  for (std::size_t pos = text.find("MOTION"); pos != std::string::npos;
       pos = text.find("MOTION", pos + 1)) {
    std::size_t b = pos, e = pos + 6;
    while (b > 0 && (text[b - 1] == ' ' || text[b - 1] == '\t')) --b;
    while (e < text.size() && (text[e] == ' ' || text[e] == '\t' || text[e] == '\r')) ++e;
    if ((b == 0 || text[b - 1] == '\n') && (e == text.size() || text[e] == '\n')) {
      motion_at = pos;
      break;
    }
  }
  if (text.find("HIERARCHY") == std::string::npos) fail(1, "HIERARCHY", "no HIERARCHY section");
  if (motion_at == std::string::npos) fail(0, "MOTION", "no MOTION section");
  Tokens t = tokenize(text, 0, motion_at, 1);
  int motion_line = 1;
  for (std::size_t i = 0; i < motion_at; ++i) motion_line += text[i] == '\n';

  auto lineAt = [&]() { return t.done() ? motion_line : t.line[t.i]; };
  auto next = [&](const char* what) -> const std::string& {
    if (t.done())
      fail(motion_line, "HIERARCHY", std::string("unexpected MOTION while reading ") + what);
    return t.text[t.i++];
  };
  auto number = [&](const char* what) {
    const int line = lineAt();
    const std::string& s = next(what);
    double v;
    if (!parseDouble(s, v) || !std::isfinite(v))
      fail(line, what, "'" + s + "' is not a finite number");
    return v;
  };
  if (next("HIERARCHY") != "HIERARCHY")
    fail(t.line[0], "HIERARCHY", "the file must start with HIERARCHY");

  // Iterative descent: a stack of open joints (-2 marks an End Site block).
  std::vector<int> stack;
  while (!t.done()) {
    const int line = lineAt();
    const std::string kw = next("keyword");
    if (kw == "ROOT" || kw == "JOINT") {
      if (kw == "ROOT" && !stack.empty()) fail(line, "ROOT", "ROOT inside another joint");
      if (kw == "JOINT" && (stack.empty() || stack.back() < 0))
        fail(line, "JOINT", "JOINT outside a joint");
      BvhJoint j;
      j.name = next("joint name");
      j.parent = stack.empty() ? -1 : stack.back();
      j.offset.setZero();
      if (out.findJoint(j.name) >= 0) fail(line, kw, "duplicate joint name '" + j.name + "'");
      if (next("'{'") != "{") fail(line, kw, "'" + j.name + "' must be followed by '{'");
      out.joints.push_back(j);
      stack.push_back(static_cast<int>(out.joints.size()) - 1);
    } else if (kw == "End") {
      if (stack.empty() || stack.back() < 0) fail(line, "End Site", "End Site outside a joint");
      if (next("Site") != "Site") fail(line, "End Site", "'End' must be followed by 'Site'");
      if (next("'{'") != "{") fail(line, "End Site", "must be followed by '{'");
      out.joints[stack.back()].end_sites.push_back(Eigen::Vector3d::Zero());
      stack.push_back(-2 - stack.back());  // -2 - parent
    } else if (kw == "OFFSET") {
      if (stack.empty()) fail(line, "OFFSET", "OFFSET outside a joint");
      Eigen::Vector3d o;
      for (int k = 0; k < 3; ++k) o(k) = number("OFFSET");
      if (stack.back() >= 0)
        out.joints[stack.back()].offset = o;
      else
        out.joints[-2 - stack.back()].end_sites.back() = o;
    } else if (kw == "CHANNELS") {
      if (stack.empty() || stack.back() < 0) fail(line, "CHANNELS", "CHANNELS outside a joint");
      BvhJoint& j = out.joints[stack.back()];
      if (!j.channels.empty()) fail(line, "CHANNELS", "second CHANNELS line for '" + j.name + "'");
      const double n = number("CHANNELS");
      if (n < 0 || n > 6 || n != std::floor(n))
        fail(line, "CHANNELS", "channel count must be 0..6");
      j.first_channel = out.channel_count;
      for (int k = 0; k < static_cast<int>(n); ++k) {
        const int cl = lineAt();
        const std::string& name = next("channel name");
        BvhChannel c;
        if (!channelFromName(name, c))
          fail(cl, "CHANNELS",
               "'" + name + "' is not a channel name (" + std::to_string(static_cast<int>(n)) +
                   " channels declared for '" + j.name + "')");
        j.channels.push_back(c);
      }
      out.channel_count += static_cast<int>(n);
    } else if (kw == "}") {
      if (stack.empty()) fail(line, "}", "unbalanced '}'");
      stack.pop_back();
    } else {
      fail(line, "HIERARCHY", "unknown keyword '" + kw + "'");
    }
  }
  if (!stack.empty())
    fail(motion_line, "HIERARCHY",
         "unbalanced braces: '" +
             std::string(stack.back() >= 0 ? out.joints[stack.back()].name : "End Site") +
             "' is not closed");
  if (out.joints.empty()) fail(motion_line, "HIERARCHY", "no joints");

  // MOTION: "Frames: N", "Frame Time: dt", rows.
  std::istringstream in(text.substr(motion_at));
  std::string line;
  int line_no = motion_line;
  std::getline(in, line);  // MOTION
  int frames = -1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ls(line);
    std::string a, b;
    ls >> a;
    if (a == "Frames:") {
      double v;
      if (!(ls >> b) || !parseDouble(b, v) || v < 0 || v != std::floor(v) ||
          v > static_cast<double>(text.size()))
        fail(line_no, "Frames",
             "'" + b + "' is not a frame count (or more frames than the file has lines)");
      frames = static_cast<int>(v);
    } else if (a == "Frame") {
      ls >> b;
      std::string c;
      double v;
      if (b != "Time:" || !(ls >> c) || !parseDouble(c, v) || !(v > 0) || !std::isfinite(v))
        fail(line_no, "Frame Time", "expected 'Frame Time: <positive seconds>'");
      out.frame_time_s = v;
      break;
    } else {
      fail(line_no, "MOTION", "expected 'Frames:' and 'Frame Time:', found '" + a + "'");
    }
  }
  if (frames < 0) fail(line_no, "MOTION", "no 'Frames:' line");
  if (!(out.frame_time_s > 0)) fail(line_no, "MOTION", "no 'Frame Time:' line");
  out.motion.resize(frames, out.channel_count);
  int row = 0;
  while (row < frames && std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ls(line);
    std::string s;
    int k = 0;
    while (ls >> s) {
      double v;
      if (!parseDouble(s, v) || !std::isfinite(v))
        fail(line_no, "frame",
             "frame " + std::to_string(row + 1) + ", value " + std::to_string(k + 1) + ": '" + s +
                 "' is not a finite number");
      if (std::abs(v) > kMaxPlausibleChannel)
        fail(line_no, "frame",
             "frame " + std::to_string(row + 1) + ", value " + std::to_string(k + 1) + ": " + s +
                 " is beyond 1e7 (degrees or file length units): not a motion");
      if (k < out.channel_count) out.motion(row, k) = v;
      ++k;
    }
    if (k != out.channel_count)
      fail(line_no, "frame",
           "frame " + std::to_string(row + 1) + " has " + std::to_string(k) +
               " values, the hierarchy has " + std::to_string(out.channel_count) + " channels");
    ++row;
  }
  if (row < frames)
    fail(line_no, "MOTION",
         "Frames: says " + std::to_string(frames) + " but the file has " + std::to_string(row) +
             " frame rows");
  return out;
}

BvhFile readBvh(const std::string& path) {
  return parseBvh(readInputFile(path, "BVH file"), path);
}

Eigen::Matrix3d bvhLocalRotation(const BvhFile& bvh, int joint, int frame) {
  const BvhJoint& j = bvh.joints.at(joint);
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  constexpr double kDeg = M_PI / 180.0;
  for (std::size_t k = 0; k < j.channels.size(); ++k) {
    const double a = bvh.motion(frame, j.first_channel + static_cast<int>(k)) * kDeg;
    switch (j.channels[k]) {
      case BvhChannel::Xrotation:
        R = R * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
        break;
      case BvhChannel::Yrotation:
        R = R * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
        break;
      case BvhChannel::Zrotation:
        R = R * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        break;
      default:
        break;
    }
  }
  return R;
}

void bvhPose(const BvhFile& bvh, int frame, BvhPose& pose) {
  if (frame < 0 || frame >= bvh.frames())
    throw std::out_of_range("bvhPose: frame " + std::to_string(frame) + " outside 0.." +
                            std::to_string(bvh.frames() - 1));
  const std::size_t n = bvh.joints.size();
  if (pose.R_PJ.size() != n) {
    pose.R_PJ.resize(n);
    pose.t_PJ.resize(n);
    pose.R_GJ.resize(n);
    pose.p_GJ.resize(n);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const BvhJoint& j = bvh.joints[i];
    pose.R_PJ[i] = bvhLocalRotation(bvh, static_cast<int>(i), frame);
    Eigen::Vector3d t = j.offset;
    bool has_position = false;
    for (std::size_t k = 0; k < j.channels.size(); ++k) {
      const int axis = static_cast<int>(j.channels[k]);
      if (axis <= 2) {
        if (!has_position) t.setZero();
        has_position = true;
        t(axis) = bvh.motion(frame, j.first_channel + static_cast<int>(k));
      }
    }
    pose.t_PJ[i] = t;
    if (j.parent < 0) {
      pose.R_GJ[i] = pose.R_PJ[i];
      pose.p_GJ[i] = t;
    } else {
      pose.R_GJ[i] = pose.R_GJ[j.parent] * pose.R_PJ[i];
      pose.p_GJ[i] = pose.p_GJ[j.parent] + pose.R_GJ[j.parent] * t;
    }
  }
}

Eigen::Vector3d bvhEndSitePosition(const BvhFile& bvh, const BvhPose& pose, int joint, int site) {
  const BvhJoint& j = bvh.joints.at(joint);
  return pose.p_GJ.at(joint) + pose.R_GJ.at(joint) * j.end_sites.at(site);
}

}  // namespace somato
