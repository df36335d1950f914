// `vins import-config`: converts a VINS-Mono / VINS-Fusion config or a Kalibr calibration into
// a vins-drt config and lists what happened to each of its keys.
#include <filesystem>
#include <iostream>

#include "app/command_runner.h"
#include "app/commands.h"
#include "config/config.h"
#include "config/config_import.h"
#include "datasets/euroc_writer.h"
#include "datasets/input_error.h"

namespace vins::app {

int import_config_command(const std::vector<std::string>& args) {
  ArgParser parser(
      "import-config",
      "Converts a VINS-Mono or VINS-Fusion config (OpenCV %YAML:1.0; VINS-Fusion's cam0_calib\n"
      "file is read relative to it), a Kalibr calibration (camchain and IMU yaml, also\n"
      "OpenVINS's kalibr_imucam_chain / kalibr_imu_chain) or a Basalt calibration.json into a\n"
      "vins-drt config for `vins run --config`, and prints one line per key: the vins-drt key\n"
      "it became, or why it was not converted. Stereo, vision-only and camera models vins-drt\n"
      "does not have (SCARAMUZZA, Basalt's pinhole-radtan8 and bal) are errors; MEI / omni\n"
      "cameras are read as omni, Kalibr's and Basalt's ds and eucm as ds and eucm, and their\n"
      "fov as pinhole with fov distortion.");
  parser.add_value("vins", "FILE", "a VINS-Mono or VINS-Fusion config");
  parser.add_value("kalibr-camchain", "FILE", "a Kalibr camchain-imucam yaml (needs --kalibr-imu)");
  parser.add_value("kalibr-imu", "FILE", "a Kalibr IMU yaml (needs --kalibr-camchain)");
  parser.add_value("basalt-calib", "FILE", "a Basalt calibration.json (camera and IMU)");
  parser.add_value("output", "FILE", "the vins-drt config to write (overwritten)", true);
  parser.add_flag("quiet", "print nothing on success");
  return run_guarded("import-config", parser, args, [&parser]() {
    const bool vins = parser.has("vins");
    const bool kalibr = parser.has("kalibr-camchain") || parser.has("kalibr-imu");
    const bool basalt = parser.has("basalt-calib");
    if (static_cast<int>(vins) + static_cast<int>(kalibr) + static_cast<int>(basalt) != 1) {
      throw UsageError(
          "give one of --vins FILE, --kalibr-camchain FILE --kalibr-imu FILE, --basalt-calib "
          "FILE");
    }
    if (kalibr && !(parser.has("kalibr-camchain") && parser.has("kalibr-imu"))) {
      throw UsageError("--kalibr-camchain and --kalibr-imu go together");
    }
    const std::string output = parser.get("output");
    if (const std::filesystem::path folder = std::filesystem::path(output).parent_path();
        !folder.empty() && !std::filesystem::is_directory(folder)) {
      throw datasets::InputError(
          datasets::InputErrorKind::kMissingPath, output, 0,
          "cannot write file: folder " + folder.string() + " does not exist");
    }
    const config::ImportedConfig imported =
        vins ? config::import_vins_config(parser.get("vins"))
        : basalt
            ? config::import_basalt_config(parser.get("basalt-calib"))
            : config::import_kalibr_config(parser.get("kalibr-camchain"), parser.get("kalibr-imu"));
    {
      std::ofstream out = datasets::open_output(output);
      out << config::to_yaml(imported.config, imported.yaml);
      datasets::check_written(out, output);
    }
    // What was written must be a config that vins run accepts.
    config::load_config(output);
    if (!parser.has("quiet")) {
      std::cout << imported.format << ": ";
      for (std::size_t i = 0; i < imported.files.size(); ++i)
        std::cout << (i ? ", " : "") << imported.files[i];
      std::cout << '\n';
      for (const std::string& line : imported.report) std::cout << "  " << line << '\n';
      std::cout << "wrote " << output << " (run it with: vins run --config " << output
                << " --dataset DIR)\n";
    }
    return 0;
  });
}

}  // namespace vins::app
