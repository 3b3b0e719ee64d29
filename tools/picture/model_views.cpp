// tools/picture/model_views.cpp -- the front and side views of a model (model_views.h).
#include "picture/model_views.h"

#include <somato/plugin/kinematics/moment_arms.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace somato::cli {

namespace {

struct Vec2 {
  double h = 0, v = 0;  // view-plane coordinates (m): horizontal to the right, vertical up
};

// An orthographic view: screen-right axis, screen-up axis, towards-the-viewer axis (ground).
struct View {
  const char* label;
  const char* left_mark;   // what lies at the left edge of the panel
  const char* right_mark;  // and at the right edge
  Vec3 right, up, toward;
};
// Front: looking at the subject from anterior (+X): the subject's right (+Z) is on the left.
// Side: looking from the subject's right (+Z): anterior (+X) is on the right.
const View kViews[2] = {
    {"FRONT (FROM ANTERIOR)", "R", "L", Vec3(0, 0, -1), Vec3(0, 1, 0), Vec3(1, 0, 0)},
    {"SIDE (FROM THE RIGHT)", "POST", "ANT", Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)},
};

Vec2 project(const View& view, const Vec3& p) { return {view.right.dot(p), view.up.dot(p)}; }

// Convex hull (Andrew's monotone chain), counter-clockwise in (h, v).
std::vector<Vec2> convexHull(std::vector<Vec2> p) {
  if (p.size() < 3) return p;
  std::sort(p.begin(), p.end(),
            [](const Vec2& a, const Vec2& b) { return a.h < b.h || (a.h == b.h && a.v < b.v); });
  auto cross = [](const Vec2& o, const Vec2& a, const Vec2& b) {
    return (a.h - o.h) * (b.v - o.v) - (a.v - o.v) * (b.h - o.h);
  };
  std::vector<Vec2> hull(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (size_t i = p.size() - 1, lower = k + 1; i > 0; --i) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], p[i - 1]) <= 0) --k;
    hull[k++] = p[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

// The outline of a display shape in a view (m, view plane), and its depth (m towards the
// viewer) of the shape's centre.
struct Outline {
  std::vector<Vec2> points;
  double depth = 0;
};

Outline shapeOutline(const View& view, const Geometry& g, const Mat3& R_GB, const Vec3& p_GB) {
  const int kSegments = 40;
  const Mat3 R = R_GB * rotationFromVector(g.pose.rotation_rad);  // shape frame in ground
  const Vec3 c = p_GB + R_GB * g.pose.position_m;
  Outline out;
  out.depth = view.toward.dot(c);
  const Vec2 c2 = project(view, c);
  std::vector<Vec2> pts;
  auto circleAround = [&](const Vec2& centre, double r) {
    for (int k = 0; k < kSegments; ++k) {
      const double a = 2 * M_PI * k / kSegments;
      pts.push_back({centre.h + r * std::cos(a), centre.v + r * std::sin(a)});
    }
  };
  switch (g.shape) {
    case Geometry::Shape::Sphere:
      circleAround(c2, g.size_m[0]);
      out.points = pts;
      return out;
    case Geometry::Shape::Capsule: {
      const Vec3 axis = R.col(1) * g.size_m[1];
      circleAround(project(view, c + axis), g.size_m[0]);
      circleAround(project(view, c - axis), g.size_m[0]);
      break;
    }
    case Geometry::Shape::Cylinder:
      for (int end = -1; end <= 1; end += 2)
        for (int k = 0; k < kSegments; ++k) {
          const double a = 2 * M_PI * k / kSegments;
          const Vec3 q =
              c + R * Vec3(g.size_m[0] * std::cos(a), end * g.size_m[1], g.size_m[0] * std::sin(a));
          pts.push_back(project(view, q));
        }
      break;
    case Geometry::Shape::Box:
      for (int i = 0; i < 8; ++i)
        pts.push_back(project(
            view, c + R * Vec3((i & 1 ? 1 : -1) * g.size_m[0], (i & 2 ? 1 : -1) * g.size_m[1],
                               (i & 4 ? 1 : -1) * g.size_m[2])));
      break;
    case Geometry::Shape::Ellipsoid: {
      // The projection of {c + R diag(a) s : |s| <= 1} is the ellipse with covariance
      // A A^T, A = P R diag(a) (P: the view's 2 x 3 projection).
      Eigen::Matrix<double, 2, 3> P;
      P.row(0) = view.right.transpose();
      P.row(1) = view.up.transpose();
      const Eigen::Matrix<double, 2, 3> A = P * R * g.size_m.asDiagonal();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(A * A.transpose());
      const Eigen::Vector2d ev = eig.eigenvalues().cwiseMax(0).cwiseSqrt();
      for (int k = 0; k < kSegments; ++k) {
        const double a = 2 * M_PI * k / kSegments;
        const Eigen::Vector2d y =
            eig.eigenvectors() * Eigen::Vector2d(ev[0] * std::cos(a), ev[1] * std::sin(a));
        pts.push_back({c2.h + y[0], c2.v + y[1]});
      }
      out.points = pts;
      return out;
    }
  }
  out.points = convexHull(pts);
  return out;
}

Rgb wireColour(WireKind kind) {
  switch (kind) {
    case WireKind::Muscle:
      return {220, 40, 40};
    case WireKind::Tendon:
      return {255, 140, 0};
    case WireKind::Ligament:
      return {40, 90, 220};
  }
  return {0, 0, 0};
}
const Rgb kCartilageColour{30, 160, 60};
const Rgb kBoneColour{232, 220, 190}, kBoneOutline{120, 108, 84};
const Rgb kStickColour{90, 90, 90}, kMarkerColour{150, 60, 170}, kInk{20, 20, 20};
const Rgb kTrialMarkerColour{0, 160, 160};

Rgb shade(Rgb c, double f) {
  auto s = [f](std::uint8_t x) { return static_cast<std::uint8_t>(std::lround(x * f)); };
  return {s(c.r), s(c.g), s(c.b)};
}

}  // namespace

void kindStyle(const Model& model, double wire_width_px, ModelViewsStyle& style) {
  const size_t n = model.wires.size() + model.cartilages.size();
  // Thin wires on big models, so that the bones stay visible.
  const double wire_w = wire_width_px > 0 ? wire_width_px : n > 100 ? 1 : 2;
  const double cartilage_w = wire_width_px > 0 ? wire_width_px : n > 100 ? 2 : 3;
  style.path_colour.clear();
  style.path_width_px.clear();
  for (const Wire& w : model.wires) {
    style.path_colour.push_back(wireColour(w.kind));
    style.path_width_px.push_back(wire_w);
  }
  for (size_t c = 0; c < model.cartilages.size(); ++c) {
    style.path_colour.push_back(kCartilageColour);
    style.path_width_px.push_back(cartilage_w);
  }
}

std::vector<LegendEntry> kindLegend() {
  return {{"muscle", wireColour(WireKind::Muscle)},
          {"tendon", wireColour(WireKind::Tendon)},
          {"ligament", wireColour(WireKind::Ligament)},
          {"cartilage", kCartilageColour},
          {"marker", kMarkerColour}};
}

ModelViews drawModelViews(const SomatoSystem& system, const Eigen::VectorXd& q,
                          const std::vector<TrialMarker>& trial_markers,
                          const ModelViewsStyle& style) {
  const Model& m = system.model();
  const Topology& t = system.topology();
  SimTK::State state = system.makeDefaultState();
  system.setCoordinates(state, q);
  system.system().realize(state, SimTK::Stage::Position);
  PoseGeometry pose;
  system.fillPoseGeometry(state, pose);
  std::vector<Mat3> R_GB;
  std::vector<Vec3> p_GB;
  computeBodyPoses(system, state, R_GB, p_GB);
  WirePaths paths(m, t);
  // The paths' points at this pose: conditional points dropped, moving points moved, the
  // points on wrap surfaces added.
  WireKinematicsData path_points(paths);
  computeWireKinematics(paths, pose, path_points);
  if (static_cast<int>(style.path_colour.size()) != paths.size() ||
      static_cast<int>(style.path_width_px.size()) != paths.size())
    throw std::invalid_argument("drawModelViews: one colour and width per path expected");
  const int height = style.height_px;

  // World-space content, then per view: outlines and polylines in view-plane metres.
  struct ViewContent {
    std::vector<Outline> bones;             // sorted far to near
    std::vector<std::vector<Vec2>> sticks;  // bodies without geometry
    std::vector<Vec2> dots;                 // body origins without geometry
    std::vector<std::vector<Vec2>> wires;   // one per path
    std::vector<Vec2> markers;
    std::vector<std::vector<Vec2>> trial;  // per trial marker: it, then its model marker if any
    double hmin = 1e300, hmax = -1e300, vmin = 1e300, vmax = -1e300;
    double dmin = 1e300, dmax = -1e300;
    void extend(const Vec2& p) {
      hmin = std::min(hmin, p.h), hmax = std::max(hmax, p.h);
      vmin = std::min(vmin, p.v), vmax = std::max(vmax, p.v);
    }
  } content[2];
  for (int vi = 0; vi < 2; ++vi) {
    const View& view = kViews[vi];
    ViewContent& vc = content[vi];
    for (size_t b = 0; b < m.bodies.size(); ++b) {
      const Body& body = m.bodies[b];
      for (const Geometry& g : body.geometry) {
        vc.bones.push_back(shapeOutline(view, g, R_GB[b], p_GB[b]));
        vc.dmin = std::min(vc.dmin, vc.bones.back().depth);
        vc.dmax = std::max(vc.dmax, vc.bones.back().depth);
        for (const Vec2& p : vc.bones.back().points) vc.extend(p);
      }
      if (!body.geometry.empty()) continue;
      const int link = t.findLink(body.name);
      std::vector<Vec2> stick = {project(view, p_GB[b]),
                                 project(view, pose.joint_origin_G_m[link])};
      const int parent = t.links[link].parent;
      if (parent >= 0) stick.push_back(project(view, pose.p_GL_m[parent]));
      for (const Vec2& p : stick) vc.extend(p);
      vc.dots.push_back(stick[0]);
      vc.sticks.push_back(stick);
    }
    std::stable_sort(vc.bones.begin(), vc.bones.end(),
                     [](const Outline& a, const Outline& b) { return a.depth < b.depth; });
    for (int i = 0; i < paths.size(); ++i) {
      std::vector<Vec2> line;
      for (int k = 0; k < path_points.point_count[i]; ++k) {
        line.push_back(project(view, path_points.point_G_m[paths.pointOffset(i) + k]));
        vc.extend(line.back());
      }
      vc.wires.push_back(line);
    }
    for (const Marker& mk : m.markers) {
      const int b = m.findBody(mk.body);
      vc.markers.push_back(project(view, p_GB[b] + R_GB[b] * mk.position_m));
      vc.extend(vc.markers.back());
    }
    for (const TrialMarker& tm : trial_markers) {
      vc.trial.push_back({project(view, tm.p_G_m)});
      vc.extend(vc.trial.back()[0]);
      const int i = tm.model_marker.empty() ? -1 : m.findMarker(tm.model_marker);
      if (i >= 0) vc.trial.back().push_back(vc.markers[i]);
    }
    if (vc.hmin > vc.hmax) vc.hmin = -0.1, vc.hmax = 0.1, vc.vmin = -0.1, vc.vmax = 0.1;
  }

  // Layout: one scale (px/m) for both views, fitted to the common vertical extent.
  const int margin = 30, title_h = 44, label_h = 22, legend_h = 30;
  const double vmin = std::min(content[0].vmin, content[1].vmin);
  const double vmax = std::max(content[0].vmax, content[1].vmax);
  double scale = (height - 2 * margin) / std::max(vmax - vmin, 1e-3);
  for (const ViewContent& vc : content)  // keep each view at most 2 x height wide
    scale = std::min(scale, (2.0 * height - 2 * margin) / std::max(vc.hmax - vc.hmin, 1e-3));
  int panel_w[2];
  for (int vi = 0; vi < 2; ++vi)
    panel_w[vi] =
        std::max(240, static_cast<int>(std::ceil((content[vi].hmax - content[vi].hmin) * scale)) +
                          2 * margin);
  const int views_w = panel_w[0] + panel_w[1];
  const int width = views_w + style.right_panel_px;
  const int total_h = title_h + label_h + height + legend_h;
  ModelViews result{Canvas(width, total_h), views_w, title_h + label_h + margin, {}, scale};
  Canvas& canvas = result.canvas;

  const std::string& title = style.title;
  canvas.text(10, 10, title, kInk, Canvas::textWidth(title, 2) + 20 <= width ? 2 : 1);
  char scale_note[96];
  std::snprintf(scale_note, sizeof scale_note,
                "%zu bodies, %zu wires, %zu cartilages, %zu markers; 10 cm = %.0f px",
                m.bodies.size(), m.wires.size(), m.cartilages.size(), m.markers.size(),
                0.1 * scale);
  canvas.text(10, 30, style.note + scale_note, kInk, 1);

  for (int vi = 0; vi < 2; ++vi) {
    const ViewContent& vc = content[vi];
    const double x0 = vi == 0 ? 0 : panel_w[0];
    const double content_w = (vc.hmax - vc.hmin) * scale;
    const double left = x0 + (panel_w[vi] - content_w) / 2;
    const double top = title_h + label_h + margin;
    auto px = [&](const Vec2& p) {
      return Point2{left + (p.h - vc.hmin) * scale, top + (vmax - p.v) * scale};
    };
    auto pxs = [&](const std::vector<Vec2>& ps) {
      std::vector<Point2> out;
      out.reserve(ps.size());
      for (const Vec2& p : ps) out.push_back(px(p));
      return out;
    };
    if (vi == 1) canvas.line(x0, title_h, x0, total_h - legend_h, {200, 200, 200}, 1);
    canvas.text(x0 + 10, title_h + 4, kViews[vi].label, kInk, 1);
    canvas.text(x0 + 6, top + height / 2.0 - margin, kViews[vi].left_mark, {120, 120, 120}, 1);
    canvas.text(x0 + panel_w[vi] - 6 - Canvas::textWidth(kViews[vi].right_mark),
                top + height / 2.0 - margin, kViews[vi].right_mark, {120, 120, 120}, 1);
    // Bones far to near, the far ones a little darker.
    for (const Outline& o : vc.bones) {
      const double f =
          vc.dmax > vc.dmin ? 0.78 + 0.22 * (o.depth - vc.dmin) / (vc.dmax - vc.dmin) : 1.0;
      canvas.fillPolygon(pxs(o.points), shade(kBoneColour, f), 1, kBoneOutline);
    }
    for (const auto& s : vc.sticks) canvas.polyline(pxs(s), kStickColour, 2);
    for (const Vec2& d : vc.dots) {
      const Point2 p = px(d);
      canvas.fillCircle(p.x, p.y, 4, kStickColour);
    }
    for (int k = 0; k < paths.size(); ++k) {
      const int i = style.path_order.empty() ? k : style.path_order[k];
      canvas.polyline(pxs(vc.wires[i]), style.path_colour[i], style.path_width_px[i]);
    }
    result.path_middle_px[vi].resize(paths.size());
    for (int i = 0; i < paths.size(); ++i) {
      const std::vector<Point2> line = pxs(vc.wires[i]);
      double total = 0, walked = 0;
      for (size_t j = 1; j < line.size(); ++j)
        total += std::hypot(line[j].x - line[j - 1].x, line[j].y - line[j - 1].y);
      result.path_middle_px[vi][i] = line.front();
      for (size_t j = 1; j < line.size(); ++j) {
        const double d = std::hypot(line[j].x - line[j - 1].x, line[j].y - line[j - 1].y);
        if (walked + d >= total / 2 && d > 0) {
          const double f = (total / 2 - walked) / d;
          result.path_middle_px[vi][i] = {line[j - 1].x + f * (line[j].x - line[j - 1].x),
                                          line[j - 1].y + f * (line[j].y - line[j - 1].y)};
          break;
        }
        walked += d;
      }
    }
    for (const Vec2& mk : vc.markers) {
      const Point2 p = px(mk);
      canvas.fillCircle(p.x, p.y, 3, kMarkerColour);
    }
    for (const std::vector<Vec2>& tm : vc.trial) {
      const Point2 p = px(tm[0]);
      if (tm.size() > 1) canvas.line(p.x, p.y, px(tm[1]).x, px(tm[1]).y, kTrialMarkerColour, 1);
      canvas.fillCircle(p.x, p.y, 4, kTrialMarkerColour);
    }
  }
  // Legend.
  const double ly = total_h - legend_h / 2.0;
  double lx = 10;
  std::vector<LegendEntry> legend = style.legend;
  if (!trial_markers.empty()) legend.push_back({"trial marker", kTrialMarkerColour});
  for (const auto& [name, colour] : legend) {
    canvas.line(lx, ly, lx + 24, ly, colour, 3);
    canvas.text(lx + 30, ly - 3.5, name, kInk, 1);
    lx += 40 + Canvas::textWidth(name) + 16;
  }

  return result;
}

}  // namespace somato::cli
