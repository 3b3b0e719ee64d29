// Marker maps (somato/core/motion/marker_map.h).
#include <somato/core/io/files.h>
#include <somato/core/motion/marker_map.h>

#include <somato/core/io/table.h>  // parseDouble, parseVec3
#include <somato/core/io/text.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace somato {

namespace {

constexpr const char* kMapElement = "marker map";

// The model's marker names (candidates for "did you mean").
std::vector<std::string> modelMarkerNameList(const Model& model) {
  std::vector<std::string> names;
  names.reserve(model.markers.size());
  for (const Marker& m : model.markers) names.push_back(m.name);
  return names;
}

// "unknown model marker 'X' (did you mean 'Y'?)" for an entry without body=.
Diagnostic unknownModelMarker(const MarkerMap& map, const MarkerMapEntry& e, const Model& model) {
  return {map.file, e.line, kMapElement, e.experimental,
          "model '" + model.name + "' has no marker '" + e.model + "'" +
              didYouMean(e.model, modelMarkerNameList(model)) +
              " (give body=B pos=x,y,z to create it)"};
}

// True when `value` is a finite number (stored in `out`).
bool mapNumber(const std::string& value, double& out) {
  return parseDouble(value, out) && std::isfinite(out);
}

}  // namespace

const MarkerMapEntry* MarkerMap::findExperimental(const std::string& name) const {
  for (const MarkerMapEntry& e : entries)
    if (e.experimental == name) return &e;
  return nullptr;
}

const MarkerMapEntry* MarkerMap::findModel(const std::string& name) const {
  for (const MarkerMapEntry& e : entries)
    if (e.model == name) return &e;
  return nullptr;
}

MarkerMap parseMarkerMap(const std::string& text_in, const std::string& file_label) {
  MarkerMap map;
  map.file = file_label;
  std::vector<Diagnostic> problems;
  std::string_view text(text_in);
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 byte order mark
  const std::vector<std::string> lines = text::split(text, '\n');
  for (size_t index = 0; index < lines.size(); ++index) {
    const int n = static_cast<int>(index) + 1;
    std::string_view line = lines[index];  // a CR of a CRLF end is whitespace below
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    const std::vector<std::string_view> f = text::splitWhitespace(line);
    if (f.empty()) continue;
    MarkerMapEntry e;
    e.experimental = std::string(f[0]);
    e.line = n;
    auto problem = [&](const std::string& message) {
      problems.push_back({file_label, n, kMapElement, e.experimental, message});
    };
    if (f.size() < 2 || f[1].find('=') != std::string_view::npos) {
      problem(
          "expected '<experimental name> <model marker> [weight=W] [max_error=E] [body=B "
          "pos=x,y,z]'");
      continue;
    }
    e.model = std::string(f[1]);
    bool ok = true, has_pos = false;
    std::vector<std::string> seen_keys;
    for (size_t k = 2; k < f.size(); ++k) {
      const std::string field(f[k]);
      const size_t eq = field.find('=');
      if (eq == std::string::npos || eq == 0) {
        problem("'" + field + "' is not key=value (keys: weight, max_error, body, pos)");
        ok = false;
        continue;
      }
      const std::string key = field.substr(0, eq), value = field.substr(eq + 1);
      bool repeated = false;
      for (const std::string& s : seen_keys) repeated = repeated || s == key;
      seen_keys.push_back(key);
      if (repeated) {
        problem("key '" + key + "' given twice");
        ok = false;
      } else if (key == "weight") {
        double w = 0;
        if (!mapNumber(value, w) || w < 0) {
          problem("weight '" + value + "' is not a finite number >= 0");
          ok = false;
        }
        e.weight = w;
      } else if (key == "max_error") {
        double m = 0;
        if (!mapNumber(value, m) || m <= 0) {
          problem("max_error '" + value + "' is not a finite number > 0 (m)");
          ok = false;
        }
        e.max_error_m = m;
      } else if (key == "body") {
        if (value.empty()) {
          problem("body= needs a body name");
          ok = false;
        }
        e.body = value;
      } else if (key == "pos") {
        const bool good = parseVec3(value, e.position_m);
        if (!good) {
          problem("pos '" + value + "' is not x,y,z (three finite numbers, m)");
          ok = false;
        }
        has_pos = true;
      } else {
        problem("unknown key '" + key + "'" +
                didYouMean(key, {"weight", "max_error", "body", "pos"}) +
                " (keys: weight, max_error, body, pos)");
        ok = false;
      }
    }
    if (ok && e.body.empty() != !has_pos) {
      problem(has_pos ? "pos= without body= (a created marker needs both)"
                      : "body= without pos= (a created marker needs both)");
      ok = false;
    }
    if (const MarkerMapEntry* d = map.findExperimental(e.experimental)) {
      problem("experimental name '" + e.experimental + "' given twice (first at line " +
              std::to_string(d->line) + ")");
      ok = false;
    } else if (const MarkerMapEntry* m = map.findModel(e.model)) {
      problem("model marker '" + e.model + "' already mapped from '" + m->experimental +
              "' (line " + std::to_string(m->line) + "): one experimental name per model marker");
      ok = false;
    }
    if (ok) map.entries.push_back(std::move(e));
  }
  if (problems.empty() && map.entries.empty())
    problems.push_back({file_label, 0, kMapElement, "", "the map has no entries"});
  if (!problems.empty()) throw InputError(problems);
  return map;
}

MarkerMap readMarkerMap(const std::string& path) {
  return parseMarkerMap(readInputFile(path, "marker map"), path);
}

std::string stripSubjectPrefix(const std::string& label) {
  const size_t colon = label.rfind(':');
  return colon == std::string::npos ? label : label.substr(colon + 1);
}

void addMapMarkers(Model& model, const MarkerMap& map) {
  std::vector<Diagnostic> problems;
  std::vector<Marker> created;
  for (const MarkerMapEntry& e : map.entries) {
    if (model.findMarker(e.model) >= 0) continue;  // the model's placement wins
    if (e.body.empty()) {
      problems.push_back(unknownModelMarker(map, e, model));
      continue;
    }
    if (model.findBody(e.body) < 0) {
      std::vector<std::string> bodies;
      for (const Body& b : model.bodies) bodies.push_back(b.name);
      problems.push_back({map.file, e.line, kMapElement, e.experimental,
                          "model '" + model.name + "' has no body '" + e.body + "'" +
                              didYouMean(e.body, bodies) + " (to create marker '" + e.model +
                              "' on)"});
      continue;
    }
    Marker m;
    m.name = e.model;
    m.body = e.body;
    m.position_m = e.position_m;
    m.weight = e.weight;
    m.where = {map.file, e.line};
    created.push_back(std::move(m));
  }
  if (!problems.empty()) throw InputError(problems);
  model.markers.insert(model.markers.end(), created.begin(), created.end());
}

MarkerNameMapping mapMarkerNames(const std::vector<std::string>& labels, const Model& model,
                                 const MarkerMap* map, bool strip_prefix,
                                 const std::string& trial_file) {
  MarkerNameMapping out;
  std::vector<Diagnostic> problems;
  if (map) {
    for (const MarkerMapEntry& e : map->entries) {
      if (model.findMarker(e.model) < 0) {
        if (e.body.empty())
          problems.push_back(unknownModelMarker(*map, e, model));
        else
          problems.push_back({map->file, e.line, kMapElement, e.experimental,
                              "model '" + model.name + "' has no marker '" + e.model +
                                  "': the map creates it on body '" + e.body +
                                  "' (addMapMarkers before building the system)"});
        continue;
      }
      out.weights[e.model] = e.weight;
      if (e.max_error_m) out.max_errors_m[e.model] = *e.max_error_m;
    }
    if (!problems.empty()) throw InputError(problems);
  }
  out.model_names.resize(labels.size());
  std::map<std::string, size_t> used;  // model marker -> first label using it
  for (size_t i = 0; i < labels.size(); ++i) {
    const std::string label = strip_prefix ? stripSubjectPrefix(labels[i]) : labels[i];
    std::string name;
    if (const MarkerMapEntry* e = map ? map->findExperimental(label) : nullptr)
      name = e->model;
    else if (model.findMarker(label) >= 0 && !(map && map->findModel(label)))
      name = label;
    if (name.empty()) {
      out.unmapped.push_back(labels[i]);
      continue;
    }
    const auto [it, inserted] = used.emplace(name, i);
    if (!inserted) {
      problems.push_back({trial_file, 0, "marker", labels[i],
                          "labels '" + labels[it->second] + "' and '" + labels[i] +
                              "' both map to model marker '" + name +
                              "' (two subjects in one file? rename or drop one)"});
      continue;
    }
    out.model_names[i] = name;
  }
  if (!problems.empty()) throw InputError(problems);
  return out;
}

}  // namespace somato
