// tools/picture/model_views.h -- the front and side views of a model in a pose, drawn on a
// Canvas (`somato model picture`, `somato picture`; docs/model-tools.md, docs/pictures.md).
//
// Two orthographic views side by side: front (seen from anterior, +X: screen right = -Z,
// up = +Y) and side (seen from the subject's right, +Z: screen right = +X, up = +Y), one
// scale (px/m) fitted so the model's height fills `height_px`. Bones are the bodies' display
// geometry projected exactly (far to near, the far ones shaded darker), bodies without
// geometry a stick figure, paths polylines through their points in the pose (the colour and
// width of each given by the caller), model markers purple dots, trial markers teal dots with
// a line to the model marker they map to. Paths are indexed as WirePaths numbers them: the
// model's wires, then its cartilages.
#pragma once

#include <somato/plugin/system/system.h>

#include "marker_input.h"
#include "picture/picture.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace somato::cli {

/// An experimental marker of a trial drawn over the model (m, in G).
struct TrialMarker {
  std::string model_marker;  ///< the model marker it maps to ("" none)
  Vec3 p_G_m;
};

/// A legend entry: a short line of `colour` and its name.
struct LegendEntry {
  std::string name;
  Rgb colour;
};

/// What to draw and how.
struct ModelViewsStyle {
  std::vector<Rgb> path_colour;       ///< per path (wires, then cartilages)
  std::vector<double> path_width_px;  ///< per path, line width (px)
  /// Drawing order of the paths (later ones on top); empty: path order.
  std::vector<int> path_order;
  std::string title;  ///< first line
  std::string note;   ///< second line, before the counts and the scale
  std::vector<LegendEntry> legend;
  int height_px = 700;     ///< height of the views (px)
  int right_panel_px = 0;  ///< width of a blank panel right of the views (px)
};

/// The drawn picture and where things landed on it.
struct ModelViews {
  Canvas canvas;
  int views_width_px = 0;  ///< x where the right panel starts
  int views_top_px = 0;    ///< y of the top of the views' drawing area
  /// Per view (0 front, 1 side), per path: the pixel halfway along its polyline.
  std::vector<Point2> path_middle_px[2];
  double scale_px_per_m = 0;
};

/// The kind colours of `somato model picture` (muscle red, tendon orange, ligament blue,
/// cartilage green) per path of `model`, and its widths (wires 2 px, cartilages 3 px; 1 and
/// 2 px on models with more than 100 paths; `wire_width_px` > 0 overrides both).
void kindStyle(const Model& model, double wire_width_px, ModelViewsStyle& style);
/// The legend of kindStyle's colours (and the model markers).
std::vector<LegendEntry> kindLegend();

/// Draws the views of the model of `system` at pose coordinates `q` (N_q, pose-file order).
ModelViews drawModelViews(const SomatoSystem& system, const Eigen::VectorXd& q,
                          const std::vector<TrialMarker>& trial_markers,
                          const ModelViewsStyle& style);

/// The experimental markers of trial `trial_path` (read as `somato ik` reads it) at its frame
/// nearest in time to t_s (its first frame if t_s is NaN); prints the lab-frame decision,
/// warnings prefixed by `command`, and appends "; markers of frame K (t = ...) of FILE" to
/// `note` (cmd_model_tools.cpp).
std::vector<TrialMarker> readTrialMarkers(const std::string& trial_path, const SomatoSystem& system,
                                          const MarkerInputOptions& marker_input, double t_s,
                                          const std::string& command, std::string& note);

/// The region of a wire or cartilage point on `body`: the body's region ("(none)" without
/// one); a virtual link's point belongs to the region of the body the link hangs from
/// (followed up the chain); "" for ground (cmd_model.cpp).
std::string regionOfPoint(const Model& m, std::string body);

}  // namespace somato::cli
