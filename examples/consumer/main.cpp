// Loads a somato model, builds its Simbody system and prints its size:
//   somato_consumer model.xml   ->   "ndof <N>" and "nwires <M>" on two lines
#include <somato/core/model/model_xml.h>
#include <somato/plugin/system/system.h>

#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " model.xml\n";
    return 2;
  }
  try {
    const somato::SomatoSystem system(somato::loadModel(argv[1]));
    std::cout << "ndof " << system.ndof() << "\n"
              << "nwires " << system.model().wires.size() << "\n";
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  return 0;
}
