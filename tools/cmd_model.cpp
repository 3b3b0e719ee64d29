// somato model info | check | export-mjcf (and the subcommands of cmd_model_*.cpp)
#include <somato/core/io/files.h>
#include "cli.h"
#include "picture/model_views.h"

#include <somato/core/io/mjcf_export.h>
#include <somato/core/model/model_xml.h>
#include <somato/core/model/topology.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <set>

namespace somato::cli {

// argv[2] is the model subcommand.
int runModelGenerate(int argc, char** argv);    // cmd_model_generate.cpp
int runModelImportOsim(int argc, char** argv);  // cmd_model_import.cpp
int runModelMirror(int argc, char** argv);      // cmd_model_generate.cpp
int runModelMomentArms(int argc, char** argv);  // cmd_model_tools.cpp
int runModelPicture(int argc, char** argv);     // cmd_model_tools.cpp
int runModelScale(int argc, char** argv);       // cmd_model_scale.cpp

std::string regionOfPoint(const Model& m, std::string body) {
  for (size_t guard = 0; guard <= m.virtual_links.size(); ++guard) {
    const int b = m.findBody(body);
    if (b >= 0) return m.bodies[b].region.empty() ? "(none)" : m.bodies[b].region;
    const int v = m.findVirtualLink(body);
    if (v < 0) return "";  // ground
    body = m.virtual_links[v].parent;
  }
  return "";
}

namespace {

const char* kModelUsage =
    "usage: somato model info M.xml\n"
    "       somato model check M.xml\n"
    "       somato model export-mjcf M.xml --out FILE\n"
    "       somato model generate --tables DIR --out FILE.xml\n"
    "       somato model import-osim IN.osim OUT.xml\n"
    "       somato model mirror M.xml [--from _r] [--to _l] [--whole] --out OUT.xml\n"
    "       somato model moment-arms --model M.xml --wire W --dof D --range a:b:n [--out F.csv]\n"
    "       somato model picture --model M.xml [--pose P.sto] --out F.png|F.svg\n"
    "       somato model scale --model M.xml --mass KG [--static T.trc --setup S.tsv]\n"
    "                          [--height M] --out S.xml\n"
    "  A model file M.xml may also be an OpenSim model M.osim (imported on the fly).\n"
    "  Run 'somato model <subcommand> --help' for a subcommand's options.\n";

// Per region (Body::region, "(none)" for bodies without one), in order of first appearance:
// links, bones, skeletal DOF, mass, and wires counted at their origin -- the first point not
// on ground (virtual links resolved to the body they hang from) -- and markers by body.
void printRegions(const Model& m, const Topology& t, std::ostream& out) {
  struct Row {
    std::string name;
    int links = 0, bones = 0, dof = 0, kinds[3] = {0, 0, 0}, cartilages = 0, markers = 0;
    double mass_kg = 0;
  };
  std::vector<Row> rows;
  auto row = [&](const std::string& region) -> Row& {
    for (Row& r : rows)
      if (r.name == region) return r;
    rows.push_back(Row{region});
    return rows.back();
  };
  for (const Body& b : m.bodies) row(b.region.empty() ? "(none)" : b.region);
  for (const Link& L : t.links) {
    if (L.is_virtual) continue;
    const Body& b = m.bodies[L.element];
    Row& r = row(b.region.empty() ? "(none)" : b.region);
    r.links++;
    r.bones += static_cast<int>(b.bones.size());
    r.dof += L.dof_count;
    r.mass_kg += b.mass_kg;
  }
  auto origin = [&](const std::vector<std::string>& bodies) {
    for (const std::string& b : bodies) {
      const std::string reg = regionOfPoint(m, b);
      if (!reg.empty()) return reg;
    }
    return std::string("(ground)");
  };
  for (const Wire& w : m.wires) {
    std::vector<std::string> bodies;
    for (const AttachmentPoint& p : w.points) bodies.push_back(p.body);
    row(origin(bodies)).kinds[static_cast<int>(w.kind)]++;
  }
  for (const Cartilage& c : m.cartilages) row(origin({c.a.body, c.b.body})).cartilages++;
  for (const Marker& mk : m.markers) row(regionOfPoint(m, mk.body)).markers++;
  // "(none)" last.
  std::stable_partition(rows.begin(), rows.end(), [](const Row& r) { return r.name != "(none)"; });
  out << "\nper region (wires counted at their origin):\n\n";
  char buf[200];
  auto line = [&](const char* region, const std::string& links, const std::string& bones,
                  const std::string& dof, const std::string& mass, const std::string& mu,
                  const std::string& te, const std::string& li, const std::string& ca,
                  const std::string& mk) {
    std::snprintf(buf, sizeof buf,
                  "| %-16s | %5s | %5s | %5s | %9s | %7s | %7s | %9s | %10s | %7s |\n", region,
                  links.c_str(), bones.c_str(), dof.c_str(), mass.c_str(), mu.c_str(), te.c_str(),
                  li.c_str(), ca.c_str(), mk.c_str());
    out << buf;
  };
  line("region", "links", "bones", "DOF", "mass (kg)", "muscles", "tendons", "ligaments",
       "cartilages", "markers");
  out << "|------------------|-------|-------|-------|-----------|---------|---------|"
         "-----------|------------|---------|\n";
  auto n = [](int v) { return std::to_string(v); };
  for (const Row& r : rows) {
    char mass[32];
    std::snprintf(mass, sizeof mass, "%.3f", r.mass_kg);
    line(r.name.c_str(), n(r.links), n(r.bones), n(r.dof), mass, n(r.kinds[0]), n(r.kinds[1]),
         n(r.kinds[2]), n(r.cartilages), n(r.markers));
  }
}

void printInfo(const Model& m, std::ostream& out) {
  const Topology t = buildTopology(m);
  int by_dof[7] = {0, 0, 0, 0, 0, 0, 0};
  int skeletal = 0;
  std::set<std::string> bones;
  double mass = 0;
  for (const Body& b : m.bodies) {
    for (const auto& bone : b.bones) bones.insert(bone);
    mass += b.mass_kg;
  }
  for (const Link& L : t.links) {
    if (L.is_virtual) continue;
    by_dof[L.dof_count]++;
    skeletal += L.dof_count;
  }
  int kinds[3] = {0, 0, 0};
  for (const Wire& w : m.wires) kinds[static_cast<int>(w.kind)]++;
  const int nvl = static_cast<int>(m.virtual_links.size());
  auto row = [&](const char* item, const std::string& value) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "| %-26s | %16s |\n", item, value.c_str());
    out << buf;
  };
  out << "Model '" << m.name << "'" << (m.source_file.empty() ? "" : " (" + m.source_file + ")")
      << "\n\n";
  row("item", "count");
  out << "|----------------------------|------------------|\n";
  row("bones", std::to_string(bones.size()) + ", in " + std::to_string(m.bodies.size()) + " links");
  row("links: 6-DOF", std::to_string(by_dof[6]));
  row("links: 3-DOF (ball joints)", std::to_string(by_dof[3]));
  row("links: 1-DOF", std::to_string(by_dof[1]));
  row("links: 0-DOF", std::to_string(by_dof[0]));
  row("skeletal DOF n_sk", std::to_string(skeletal));
  row("virtual links n_VL", std::to_string(nvl) + " (" + std::to_string(6 * nvl) + " DOF)");
  row("total DOF N_G", std::to_string(t.ndof));
  row("muscle wires N_m", std::to_string(kinds[0]));
  row("tendon wires", std::to_string(kinds[1]));
  row("ligament wires", std::to_string(kinds[2]));
  row("cartilage springs", std::to_string(m.cartilages.size()));
  row("all wires N_l", std::to_string(m.wires.size() + m.cartilages.size()));
  out << "\n";
  char buf[120];
  std::snprintf(buf, sizeof buf, "total mass %.3f kg, %zu markers\n", mass, m.markers.size());
  out << buf;
  printRegions(m, t, out);
}

}  // namespace

int runModel(int argc, char** argv) {
  setCurrentCommand("model", kModelUsage);
  if (argc < 3) throw UsageError("which model subcommand?");
  const std::string sub = argv[2];
  if (sub == "--help" || sub == "-h") throw HelpRequest{kModelUsage};
  if (sub == "info" || sub == "check") {
    const std::string usage =
        sub == "info" ? "usage: somato model info M.xml\n"
                        "  Prints the dimensions of a model (the paper's Table 1 layout), its\n"
                        "  total mass (kg), markers and regions.\n"
                      : "usage: somato model check M.xml\n"
                        "  Validates a model and prints every problem with its file and line\n"
                        "  (exit status 1 if there is any).\n";
    Args args(argc, argv, 3, {}, {}, usage);
    const std::string path = args.onePositional("model file");
    if (sub == "check") {
      try {
        const Model m = loadModelFile(path);
        std::cout << path << ": ok (" << m.bodies.size() << " bodies, " << m.virtual_links.size()
                  << " virtual links, " << m.wires.size() << " wires, " << m.cartilages.size()
                  << " cartilages, " << m.markers.size() << " markers)\n";
        return 0;
      } catch (const InputError& e) {
        for (const Diagnostic& d : e.problems()) std::cout << d.str() << '\n';
        std::cout << e.problems().size() << " problem(s) in " << path << '\n';
        return 1;
      }
    }
    printInfo(loadModelFile(path), std::cout);
    return 0;
  }
  if (sub == "generate") return runModelGenerate(argc, argv);
  if (sub == "import-osim") return runModelImportOsim(argc, argv);
  if (sub == "mirror") return runModelMirror(argc, argv);
  if (sub == "moment-arms") return runModelMomentArms(argc, argv);
  if (sub == "picture") return runModelPicture(argc, argv);
  if (sub == "scale") return runModelScale(argc, argv);
  if (sub == "export-mjcf") {
    Args args(argc, argv, 3, {"--out"}, {},
              "usage: somato model export-mjcf M.xml --out FILE\n"
              "  Writes the model as MuJoCo MJCF (wires as spatial tendons).\n");
    const Model m = loadModelFile(args.onePositional("model file"));
    const std::string out = args.required("--out");
    writeFileAtomically(out, exportMjcf(m));
    std::cout << "wrote " << out << '\n';
    return 0;
  }
  throw UsageError("unknown model subcommand '" + sub + "'");
}

}  // namespace somato::cli
