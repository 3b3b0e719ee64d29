// somato view --model M --results DIR --out V.html (docs/pictures.md)
#include "cli.h"

namespace somato::cli {

int runView(int argc, char** argv) {
  Args args(argc, argv, 2, {}, {}, "usage: somato view\n");
  throw UsageError("not available");
}

}  // namespace somato::cli
