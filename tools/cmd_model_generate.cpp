// somato model generate | mirror -- model authoring (docs/human53.md).
#include <somato/core/io/files.h>
#include "cli.h"

#include <somato/core/model/mirror.h>
#include <somato/core/model/model_tables.h>
#include <somato/core/model/model_xml.h>

#include <fstream>
#include <iostream>

namespace somato::cli {
namespace {

void writeText(const std::string& path, const std::string& text) {
  writeFileAtomically(path, text);
}

}  // namespace

// somato model generate --tables DIR --out FILE.xml
int runModelGenerate(int argc, char** argv) {
  Args args(argc, argv, 3, {"--tables", "--out"}, {},
            "usage: somato model generate --tables DIR --out FILE.xml\n"
            "  Writes a model file from the authoring tables in DIR (every problem in the\n"
            "  tables is printed with its file and line; exit status 1).\n");
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const std::string dir = args.required("--tables"), out = args.required("--out");
  std::string xml;
  try {
    xml = generateModelXml(dir);
  } catch (const InputError& e) {
    for (const Diagnostic& d : e.problems()) std::cerr << d.str() << '\n';
    std::cerr << e.problems().size() << " problem(s) in the tables of " << dir << '\n';
    return 1;
  }
  writeText(out, xml);
  const Model m = parseModel(xml, out);
  std::cout << "wrote " << out << " (" << m.bodies.size() << " bodies, " << m.virtual_links.size()
            << " virtual links, " << m.wires.size() << " wires, " << m.cartilages.size()
            << " cartilages, " << m.markers.size() << " markers)\n";
  return 0;
}

// somato model mirror M.xml --from _r --to _l --out OUT.xml [--whole]
int runModelMirror(int argc, char** argv) {
  Args args(argc, argv, 3, {"--from", "--to", "--out", "--marker-from", "--marker-to"}, {"--whole"},
            "usage: somato model mirror M.xml [--from _r] [--to _l] [--marker-from S]\n"
            "         [--marker-to S] [--whole] --out OUT.xml\n"
            "  Mirrors one side of a model onto the other: bodies, wires and markers named\n"
            "  with the --from suffix are copied with the --to suffix (markers with\n"
            "  --marker-from/--marker-to); --whole mirrors the whole model.\n");
  const std::string& model_path = args.onePositional("model file");
  MirrorNames names;
  names.from = args.get("--from", names.from);
  names.to = args.get("--to", names.to);
  names.marker_from = args.get("--marker-from", names.marker_from);
  names.marker_to = args.get("--marker-to", names.marker_to);
  if (names.from.empty() || names.to.empty() || names.from == names.to)
    throw UsageError("--from and --to must be two different non-empty suffixes");
  const Model in = loadModelFile(model_path);
  const Model out = args.has("--whole") ? mirrorModel(in, names) : mirrorSide(in, names);
  const std::vector<Diagnostic> problems = validate(out);
  if (!problems.empty()) throw InputError(problems);
  const std::string path = args.required("--out");
  saveModel(out, path);
  std::cout << "wrote " << path << (args.has("--whole") ? " (whole model mirrored)" : "") << " ("
            << out.bodies.size() << " bodies, " << out.wires.size() << " wires)\n";
  return 0;
}

}  // namespace somato::cli
