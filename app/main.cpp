// `vins`: monocular visual-inertial odometry, one binary with subcommands.
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/version.h"

namespace {

constexpr const char* kUsage =
    "usage: vins <command> [options]\n"
    "\n"
    "commands:\n"
    "  run            estimate a trajectory from a EuRoC/ASL folder\n"
    "  eval           compare an estimated trajectory with ground truth (ATE, RPE, plot)\n"
    "  sim            write a synthetic EuRoC/ASL sequence with exact ground truth\n"
    "  init-bench     benchmark the visual-inertial initializers on windows of a sequence\n"
    "  track-bench    time the KLT feature tracker alone on a EuRoC/ASL folder\n"
    "  bench          end-to-end benchmark: simulated suite, run, evaluate, results table\n"
    "  import-config  convert a VINS-Mono / VINS-Fusion config or a Kalibr calibration\n"
    "  bag-to-euroc   convert a ROS 1 or ROS 2 bag of a camera and an IMU into a EuRoC/ASL folder\n"
    "  info           what a EuRoC/ASL folder holds: calibration, rates, gaps, ground truth\n"
    "\n"
    "Run 'vins <command> --help' for the options of a command, 'vins --version' for the\n"
    "version and the source commit of this build.\n";

constexpr const char* kCommands =
    "commands: run, eval, sim, init-bench, track-bench, bench, import-config, bag-to-euroc, info";

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "vins: no command given (" << kCommands << "; see 'vins --help')\n";
    return 2;
  }
  const std::string command = argv[1];
  if (command == "--help" || command == "-h" || command == "help") {
    std::cout << kUsage;
    return 0;
  }
  if (command == "--version") {
    std::cout << "vins-drt " << vins::app::version() << " (commit " << vins::app::source_commit()
              << ")\n";
    return 0;
  }
  const std::vector<std::string> args(argv + 2, argv + argc);
  try {
    if (command == "run") return vins::app::run_command(args);
    if (command == "eval") return vins::app::eval_command(args);
    if (command == "sim") return vins::app::sim_command(args);
    if (command == "init-bench") return vins::app::init_bench_command(args);
    if (command == "track-bench") return vins::app::track_bench_command(args);
    if (command == "bench") return vins::app::bench_command(args);
    if (command == "import-config") return vins::app::import_config_command(args);
    if (command == "bag-to-euroc") return vins::app::bag_command(args);
    if (command == "info") return vins::app::info_command(args);
  } catch (const std::exception& e) {
    std::cerr << "vins " << command << ": internal error: " << e.what() << '\n';
    return 1;
  }
  std::cerr << "vins: unknown command '" << command << "' (" << kCommands
            << "; see 'vins --help')\n";
  return 2;
}
