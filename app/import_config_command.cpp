// `vins import-config`: converts a VINS-Mono or VINS-Fusion config into a vins-drt config and
// lists what happened to each of its keys.
#include <filesystem>
#include <fstream>
#include <iostream>

#include "app/command_runner.h"
#include "app/commands.h"
#include "config/config.h"
#include "config/vins_import.h"
#include "datasets/input_error.h"

namespace vins::app {

int import_config_command(const std::vector<std::string>& args) {
  ArgParser parser("import-config",
                   "Converts a VINS-Mono or VINS-Fusion config (OpenCV %YAML:1.0; VINS-Fusion's\n"
                   "cam0_calib file is read relative to it) into a vins-drt config for\n"
                   "`vins run --config`, and prints one line per VINS key: the vins-drt key it\n"
                   "became, or why it was not converted. Stereo, vision-only and MEI or\n"
                   "SCARAMUZZA cameras are errors.");
  parser.add_value("vins", "FILE", "the VINS-Mono or VINS-Fusion config", true);
  parser.add_value("output", "FILE", "the vins-drt config to write (overwritten)", true);
  parser.add_flag("quiet", "print nothing on success");
  return run_guarded("import-config", parser, args, [&parser]() {
    const std::string output = parser.get("output");
    if (const std::filesystem::path folder = std::filesystem::path(output).parent_path();
        !folder.empty() && !std::filesystem::is_directory(folder)) {
      throw datasets::InputError(
          datasets::InputErrorKind::kMissingPath, output, 0,
          "cannot write file: folder " + folder.string() + " does not exist");
    }
    const config::VinsImport imported = config::import_vins_config(parser.get("vins"));
    {
      std::ofstream out(output);
      out << config::to_yaml(imported.config, imported.yaml) << std::flush;
      if (!out) {
        throw datasets::InputError(datasets::InputErrorKind::kMissingPath, output, 0,
                                   "cannot write file");
      }
    }
    // What was written must be a config that vins run accepts.
    config::load_config(output);
    if (!parser.has("quiet")) {
      std::cout << parser.get("vins") << ": " << config::to_string(imported.format) << " config\n";
      for (const std::string& line : imported.report) std::cout << "  " << line << '\n';
      std::cout << "wrote " << output << " (run it with: vins run --config " << output
                << " --dataset DIR)\n";
    }
    return 0;
  });
}

}  // namespace vins::app
