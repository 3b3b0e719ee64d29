// somato/core/model/model_xml.h -- reading, validating and writing model files
// (docs/model-format.md).
#pragma once

#include <somato/core/model/diagnostics.h>
#include <somato/core/model/model.h>

#include <string>
#include <vector>

namespace somato {

/// Reads and validates a model file. Throws InputError listing *every* problem found
/// (XML syntax, unknown elements/attributes, bad numbers, consistency rules), each naming
/// file:line and the element; throws nothing else for bad content.
Model loadModel(const std::string& path);

/// The same from a string; `file_label` is used in messages (and in each element's `where`)
/// in place of a path; Model::source_file stays empty.
Model parseModel(const std::string& xml, const std::string& file_label = "<string>");

/// Consistency rules of docs/model-format.md on a model made in code or loaded:
/// finite numbers, positive mass and inertia for bodies (principal moments > 0, triangle
/// inequality), unique names, known parents/bodies, one tree rooted at ground, wires with
/// >= 2 points on >= 2 distinct links, tendon couplings to muscles, positive parameters.
/// Returns all problems (empty = consistent).
std::vector<Diagnostic> validate(const Model& model);

/// Writes a model as XML; numbers with 17 significant digits, so that
/// parseModel(writeModel(m)) reproduces m exactly (except `where` and `source_file`).
std::string writeModel(const Model& model);
void saveModel(const Model& model, const std::string& path);

}  // namespace somato
