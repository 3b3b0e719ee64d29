// somato/core/motion/marker_map.h -- marker maps: the labels of a trial file (OpenSim's
// "R.ASIS", Vicon's "A22:RKNE", ...) -> the markers of a model (human53's "RASI", "RKNE").
// See docs/motion-capture.md, section "Marker maps".
//
// File format (text; fields separated by tabs or blanks; '#' starts a comment; a UTF-8 byte
// order mark and CRLF line ends are accepted), one line per experimental marker:
//
//     <experimental name>  <model marker>  [weight=W] [max_error=E] [body=B pos=x,y,z]
//
//   weight     IK weight (finite, >= 0; default 1)
//   max_error  expected largest IK error of this marker (m, finite, > 0; optional)
//   body, pos  the model lacks the marker: addMapMarkers CREATES it on body B at p_BM = pos
//              (m, in B's frame; e.g. a cluster marker on the thigh). A marker the model has
//              keeps the model's placement (body and pos are then ignored).
// Names cannot contain blanks, tabs or '#'. Errors (InputError naming file:line): a line
// with one field, an unknown key, a key given twice, a bad number, body without pos or pos
// without body, an experimental name given twice, two experimental names on one model
// marker, a map without entries; with the model (addMapMarkers, mapMarkerNames): a model
// marker the model lacks and no body= ("did you mean"), an unknown body.
//
// Example:
//   MarkerMap map = readMarkerMap("models/markers/opensim_gait.map.tsv");
//   addMapMarkers(model, map);                              // cluster markers, before the system
//   MarkerNameMapping names = mapMarkerNames(trc.marker_names, model, &map, false);
#pragma once

#include <somato/core/model/model.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace somato {

/// One line of a marker map.
struct MarkerMapEntry {
  std::string experimental;           ///< label in the trial file
  std::string model;                  ///< model marker name
  double weight = 1;                  ///< IK weight (>= 0)
  std::optional<double> max_error_m;  ///< expected largest IK error (m)
  std::string body;                   ///< non-empty: create the marker on this body if absent
  Vec3 position_m = Vec3::Zero();     ///< p_BM of a created marker (m)
  int line = 0;                       ///< line in the map file
};

/// A whole marker map, entries in file order.
struct MarkerMap {
  std::string file;  ///< path it was read from (for messages)
  std::vector<MarkerMapEntry> entries;
  /// The entry of experimental label `name` (exact, case-sensitive), nullptr if none.
  const MarkerMapEntry* findExperimental(const std::string& name) const;
  /// The entry whose model marker is `name`, nullptr if none.
  const MarkerMapEntry* findModel(const std::string& name) const;
};

/// Reads a map file (format above). Throws InputError naming file:line for every problem
/// the file alone shows (all at once), and for a file that cannot be opened.
MarkerMap readMarkerMap(const std::string& path);
/// The same from text; `file_label` names the input in messages.
MarkerMap parseMarkerMap(const std::string& text, const std::string& file_label);

/// "A22:RKNE" -> "RKNE" (everything up to and including the last ':'); other names unchanged.
std::string stripSubjectPrefix(const std::string& label);

/// Adds to `model` the markers `map` creates (body= entries whose model marker is absent),
/// with the map's weight and `where` = the map's file:line. Throws InputError (map file:line,
/// all problems at once) for an entry whose model marker is absent and that has no body=
/// (with "did you mean"), and for an unknown body.
void addMapMarkers(Model& model, const MarkerMap& map);

/// Trial labels -> model marker names, one per label ("" = not mapped / not in model).
struct MarkerNameMapping {
  std::vector<std::string> model_names;        ///< per trial label, "" if unused
  std::vector<std::string> unmapped;           ///< trial labels that map to nothing
  std::map<std::string, double> weights;       ///< model marker -> weight from the map
  std::map<std::string, double> max_errors_m;  ///< model marker -> max_error from the map
};

/// Without a map (nullptr): identity (label == model marker name when the model has it).
/// With a map: a label the map lists takes its model marker; a label the map does not list
/// falls back to the identity when the model has that marker and no map entry names it.
/// strip_prefix: apply stripSubjectPrefix to the labels first. `weights` and `max_errors_m`
/// hold every map entry (the model has all their markers). Throws InputError naming the
/// map's file:line for a map entry whose model marker the model lacks (no body=: "did you
/// mean"; body=: addMapMarkers was not called), and naming `trial_file` for two labels that
/// map to one model marker (e.g. two subjects' "A:RKNE" and "B:RKNE" after stripping).
MarkerNameMapping mapMarkerNames(const std::vector<std::string>& labels, const Model& model,
                                 const MarkerMap* map, bool strip_prefix,
                                 const std::string& trial_file = "");

}  // namespace somato
