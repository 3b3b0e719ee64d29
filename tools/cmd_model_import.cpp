// somato model import-osim IN.osim OUT.xml [--min-mass KG] [--min-inertia KGM2]
//                          [--keep-ground-welds]   (docs/opensim.md)
#include "cli.h"

#include <somato/core/io/osim_import.h>
#include <somato/core/model/model_xml.h>

#include <iostream>

namespace somato::cli {

namespace {

const char* kImportUsage =
    "usage: somato model import-osim IN.osim OUT.xml [--min-mass KG] [--min-inertia KGM2]\n"
    "                                [--keep-ground-welds]\n"
    "  Imports an OpenSim model (file Versions 20300 to 4xxxx; docs/opensim.md): bodies,\n"
    "  joints as custom joints with OpenSim's coordinate names (so OpenSim's .mot/.sto\n"
    "  coordinate files load as pose tables), locked coordinates and coordinate couplers baked\n"
    "  into the joint functions, muscles (F_max, l_opt, l_ts, pennation, v_max) with fixed,\n"
    "  conditional and moving path points and their wraps, wrap surfaces, markers. Prints the\n"
    "  counts and one line per element left out or changed (file:line), then writes OUT.xml.\n"
    "  --min-mass KG: mass given to massless bodies (default 1e-4 kg).\n"
    "  --min-inertia KGM2: least moment added to invalid inertias (default 1e-8 kg m^2).\n"
    "  --keep-ground-welds: keep massless bodies welded to ground as bodies (default: merged\n"
    "  into ground).\n"
    "  Every other subcommand also takes an .osim file where it takes a model file.\n";

}  // namespace

int runModelImportOsim(int argc, char** argv) {
  Args args(argc, argv, 3, {"--min-mass", "--min-inertia"}, {"--keep-ground-welds"}, kImportUsage);
  if (args.positional().size() != 2)
    throw UsageError("expected IN.osim and OUT.xml (" + std::to_string(args.positional().size()) +
                     " file name(s) given)");
  const std::string in = args.positional()[0], out = args.positional()[1];
  OsimImportOptions options;
  options.min_mass_kg = args.number("--min-mass", options.min_mass_kg);
  options.min_inertia_kgm2 = args.number("--min-inertia", options.min_inertia_kgm2);
  if (!(options.min_mass_kg > 0)) throw UsageError("--min-mass must be > 0");
  if (!(options.min_inertia_kgm2 > 0)) throw UsageError("--min-inertia must be > 0");
  options.merge_massless_ground_welds = !args.has("--keep-ground-welds");
  const OsimImport imported = importOsim(in, options);
  std::cout << in << ": " << formatOsimReport(imported);
  saveModel(imported.model, out);
  std::cout << "wrote " << out << '\n';
  return 0;
}

}  // namespace somato::cli
