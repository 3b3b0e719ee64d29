// somato/core/model/model_tables.h -- builds a model from readable source tables (the way
// models/human53.xml is authored; format in docs/human53.md, "Source tables").
//
// A table directory holds whitespace-separated text tables, one row per line, `#` starting a
// comment: model.tsv (name, description, anthropometry, kind defaults), segments.tsv (mass
// fraction of each anthropometric segment), bodies.tsv (one link per row: joint, neutral
// position of its origin in the world, mass share of a segment, COM, radii of gyration,
// ranges), bones.tsv, geometry.tsv, virtual_links.tsv, markers.tsv, contacts.tsv (optional,
// floor contact points), and every wires_*.tsv
// (wires and cartilages, points in the bone-local frame of their body, metres).
//
// Conventions: ISB frames (X anterior, Y superior, Z right); at the neutral pose every body
// and joint frame is aligned with the world, so a body-local point is its world position
// minus the body origin. Only the right side (names ending in "_r") and the midline are in
// the tables; the left side is made by mirrorSide (mirror.h). Muscle forces are
// PCSA x specific tension; slack lengths (muscles, tendons: neutral length; ligaments:
// neutral length x ligament_slack_ratio, or x the row's slack_ratio=) and cartilage rest lengths
// (neutral distance) are computed from the neutral geometry.
#pragma once

#include <somato/core/model/diagnostics.h>
#include <somato/core/model/model.h>

#include <string>

namespace somato {

/// Reads every table in `directory` and builds the model (right side, midline, then the
/// mirrored left side). Throws InputError listing every problem, each naming the table file
/// and line (bad rows, unknown names, and the consistency rules of validate()).
Model generateModelFromTables(const std::string& directory);

/// The model file text the generator writes: the contents of `directory`/header.txt as the
/// leading XML comment, then writeModel(generateModelFromTables(directory)) (without the XML
/// declaration). Deterministic: the committed models/human53.xml is exactly this text.
/// Throws as generateModelFromTables, and std::runtime_error if header.txt cannot be read or
/// contains "--".
std::string generateModelXml(const std::string& directory);

}  // namespace somato
