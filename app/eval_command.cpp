#include <iostream>

#include "app/commands.h"

namespace vins::app {

int eval_command(const std::vector<std::string>& /*args*/) {
  std::cerr << "vins: this subcommand is being written\n";
  return 1;
}

}  // namespace vins::app
