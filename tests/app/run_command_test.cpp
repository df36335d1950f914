// `vins run` as a user calls it: exit codes, one-line errors, outputs on the real static clip.
#include <gtest/gtest.h>

#include "app/cli_test_util.h"
#include "app/version.h"
#include "datasets/png_test_writer.h"

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;
using vins::test::read_file;
using Result = vins::test::CliResult;

Result run(const std::string& args) { return vins::test::run_vins(args); }

const std::string kClip = std::string(VINS_SHARED_DATA_DIR) + "/euroc_v101_static_clip";
const std::string kEurocConfig = std::string(VINS_SOURCE_DIR) + "/config/euroc/euroc_mono_imu.yaml";
const std::string kSimConfig = std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml";

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("vins_run_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(VinsCommand, NoArgumentsIsOneLineAndExits2) {
  const Result r = run("");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "vins: no command given (commands: run, eval, sim, init-bench, track-bench, bench, "
            "import-config, bag-to-euroc, info; see 'vins --help')\n");
}

TEST(VinsCommand, UnknownCommandExits2) {
  const Result r = run("fly");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "vins: unknown command 'fly' (commands: run, eval, sim, init-bench, track-bench, "
            "bench, import-config, bag-to-euroc, info; see 'vins --help')\n");
}

TEST(VinsCommand, HelpExits0) {
  EXPECT_EQ(run("--help").code, 0);
  for (const char* cmd : {"run", "eval", "sim", "init-bench", "import-config", "bag-to-euroc"}) {
    const Result r = run(std::string(cmd) + " --help");
    EXPECT_EQ(r.code, 0) << cmd;
    EXPECT_NE(r.out.find(std::string("usage: vins ") + cmd), std::string::npos) << r.out;
  }
}

TEST(VinsCommand, VersionNamesTheReleaseAndTheSourceCommit) {
  const Result r = run("--version");
  EXPECT_EQ(r.code, 0);
  const std::string commit = vins::app::source_commit();
  EXPECT_EQ(r.out, "vins-drt " + std::string(vins::app::version()) + " (commit " + commit + ")\n");
  // A checkout's stamp is one of its commits (HEAD when built, so HEAD or an ancestor of it),
  // 12 hex digits, "-modified" if a tracked file differed; "unknown" outside a checkout.
  const std::string git = "git -c 'safe.directory=*' -C '" + std::string(VINS_SOURCE_DIR) + "' ";
  const Result top = vins::test::run_shell(git + "rev-parse --show-toplevel 2>/dev/null");
  if (top.code == 0 && fs::equivalent(top.out.substr(0, top.out.size() - 1), VINS_SOURCE_DIR)) {
    ASSERT_GE(commit.size(), 12u) << commit;
    const std::string hash = commit.substr(0, 12);
    EXPECT_EQ(hash.find_first_not_of("0123456789abcdef"), std::string::npos) << commit;
    EXPECT_EQ(vins::test::run_shell(git + "merge-base --is-ancestor " + hash + " HEAD").code, 0)
        << commit << " is not HEAD or an ancestor of it";
    EXPECT_TRUE(commit.size() == 12 || commit.substr(12) == "-modified" ||
                commit.substr(12) == "-unknown-state")
        << commit;
  } else {
    EXPECT_EQ(commit, "unknown");
  }
}

TEST(VinsRun, MissingRequiredOptionExits2) {
  const Result r = run("run --dataset " + kClip);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "vins run: missing required option '--config' (see 'vins run --help')\n");
}

TEST(VinsRun, UnknownOptionExits2) {
  const Result r = run("run --config x --dataset y --bogus");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "vins run: unknown option '--bogus' (see 'vins run --help')\n");
}

TEST(VinsRun, BadSetOverrideExits3WithKey) {
  const fs::path out = temp_dir("badset");
  const Result r = run("run --config " + kEurocConfig + " --dataset " + kClip + " --output " +
                       out.string() + " --set tracker.max_features=0");
  EXPECT_EQ(r.code, 3);
  EXPECT_EQ(r.out, "vins run: error: --set: tracker.max_features: must be in [1, 2000]\n");
}

TEST(VinsRun, WriteCalibrationOfARunThatNeverInitializedExits4) {
  // The static clip never initializes: the start values would pass for calibrated ones.
  const fs::path out = temp_dir("nocalib");
  const fs::path file = out / "calibrated.yaml";
  const Result r = run("run --quiet --config " + kEurocConfig + " --dataset " + kClip +
                       " --output " + out.string() +
                       " --set tracker.max_features=100 --set calibration.extrinsic=calibrate"
                       " --write-calibration " +
                       file.string());
  EXPECT_EQ(r.code, 4) << r.out;
  EXPECT_EQ(r.out, "vins run: error: --write-calibration " + file.string() +
                       ": not written, nothing was estimated: the run never initialized\n");
  EXPECT_FALSE(fs::exists(file));
  const std::string summary = read_file(out / "summary.json");
  EXPECT_NE(summary.find("\"calibration_not_written\": \"nothing was estimated: the run never "
                         "initialized\""),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find("\"initialized\": false"), std::string::npos);
  EXPECT_NE(summary.find("\"vins_version\": \"" + std::string(vins::app::version()) + "\""),
            std::string::npos);
  EXPECT_NE(summary.find("\"source_commit\": \"" + std::string(vins::app::source_commit()) + "\""),
            std::string::npos);
}

TEST(VinsRun, WriteCalibrationIntoAMissingFolderExits10BeforeTheRun) {
  const fs::path out = temp_dir("calibfolder");
  const Result r =
      run("run --quiet --config " + kEurocConfig + " --dataset " + kClip + " --output " +
          out.string() + " --write-calibration /nonexistent/folder/c.yaml");
  EXPECT_EQ(r.code, 10);
  EXPECT_EQ(r.out,
            "vins run: error: /nonexistent/folder/c.yaml: cannot write file: folder "
            "/nonexistent/folder does not exist\n");
  EXPECT_FALSE(fs::exists(out / "trajectory.tum"));  // nothing was run
}

// --load-map / --save-map: loop closure must be on; a map that is missing or is not one, or a
// folder that does not exist, is found before the run.
TEST(VinsRun, MapOptionsAreCheckedBeforeTheRun) {
  const fs::path out = temp_dir("mapoptions");
  const std::string base =
      "run --quiet --config " + kEurocConfig + " --dataset " + kClip + " --output " + out.string();
  Result r = run(base + " --load-map m.bin");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "vins run: option '--load-map' needs loop closure (loop.enable: true, or --set "
            "loop.enable=true) (see 'vins run --help')\n");
  r = run(base + " --save-map m.bin");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "vins run: option '--save-map' needs loop closure (loop.enable: true, or --set "
            "loop.enable=true) (see 'vins run --help')\n");
  r = run(base + " --set loop.enable=true --load-map /nonexistent/m.bin");
  EXPECT_EQ(r.code, 10);
  EXPECT_EQ(r.out, "vins run: error: /nonexistent/m.bin: file does not exist\n");
  std::ofstream(out / "notamap.bin") << "hello";
  r = run(base + " --set loop.enable=true --load-map " + (out / "notamap.bin").string());
  EXPECT_EQ(r.code, 11);
  EXPECT_EQ(r.out, "vins run: error: " + (out / "notamap.bin").string() +
                       ": not a vins-drt map (vins run --save-map writes them)\n");
  r = run(base + " --set loop.enable=true --save-map /nonexistent/folder/m.bin");
  EXPECT_EQ(r.code, 10);
  EXPECT_EQ(r.out,
            "vins run: error: /nonexistent/folder/m.bin: cannot write file: folder "
            "/nonexistent/folder does not exist\n");
  EXPECT_FALSE(fs::exists(out / "trajectory.tum"));  // nothing was run
}

TEST(VinsRun, StartPastTheLastImageExits2BeforeTheRun) {
  const fs::path out = temp_dir("startpast");
  const Result r = run("run --quiet --config " + kEurocConfig + " --dataset " + kClip +
                       " --output " + out.string() + " --start 100");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "vins run: option '--start' (100 s) is past the last image (4.7 s after the first) "
            "(see 'vins run --help')\n");
  EXPECT_FALSE(fs::exists(out / "trajectory.tum"));
}

TEST(VinsRun, AnOutputThatCannotBeWrittenExits10) {
  const fs::path out = temp_dir("diskfull");
  fs::create_symlink("/dev/full", out / "summary.json");  // every write fails: ENOSPC
  const Result r = run("run --quiet --config " + kEurocConfig + " --dataset " + kClip +
                       " --output " + out.string());
  EXPECT_EQ(r.code, 10);
  EXPECT_EQ(r.out, "vins run: error: " + (out / "summary.json").string() + ": write failed\n");
}

TEST(VinsRun, MissingDatasetExits10) {
  const fs::path out = temp_dir("nodata");
  const Result r =
      run("run --config " + kEurocConfig + " --dataset /nonexistent/seq --output " + out.string());
  EXPECT_EQ(r.code, 10);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_EQ(r.out.rfind("vins run: error: /nonexistent/seq", 0), 0u) << r.out;
}

TEST(VinsRun, StaticClipRunsToTheEndAndNeverInitializes) {
  const fs::path out = temp_dir("static");
  const Result r = run("run --config " + kEurocConfig + " --dataset " + kClip + " --output " +
                       out.string() + " --set tracker.max_features=100 --save-tracks");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("frames        95 of 95 processed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("initialized   no"), std::string::npos) << r.out;
  const std::string summary = read_file(out / "summary.json");
  EXPECT_NE(summary.find("\"frames\": 95,"), std::string::npos);
  EXPECT_NE(summary.find("\"initialized\": false"), std::string::npos);
  EXPECT_NE(summary.find("\"timing_ms\""), std::string::npos);
  // Nothing estimated while the drone sits still: header lines only.
  const std::string tum = read_file(out / "trajectory.tum");
  EXPECT_EQ(std::count(tum.begin(), tum.end(), '\n'), 1) << tum;
  // Every frame's tracks are in tracks.csv, at most 100 per frame.
  const std::string tracks = read_file(out / "tracks.csv");
  EXPECT_EQ(tracks.rfind("t_ns,id,u,v,x_norm,y_norm\n", 0), 0u);
  const auto rows = std::count(tracks.begin(), tracks.end(), '\n') - 1;
  EXPECT_GT(rows, 95 * 80);
  EXPECT_LE(rows, 95 * 100);
  // The effective config records the override.
  EXPECT_NE(read_file(out / "config.yaml").find("max_features: 100"), std::string::npos);
}

// Damaged images found by fuzzing: OpenCV's libpng and libjpeg printed lines of their own before
// the error, and took a gray PNG with twice its image data with only a warning (the run went on,
// exit 0). Each now stops the run with one line on stderr, naming the file and what is wrong.
TEST(VinsRun, ADamagedImageIsOneLineOnStderrAndExits14) {
  namespace png = vins::datasets::testing;
  const fs::path dir = temp_dir("damaged_image");
  const fs::path data = dir / "sim";
  ASSERT_EQ(
      run("sim --trajectory figure8 --duration 3 --seed 1 --quiet --output " + data.string()).code,
      0);
  const fs::path image = data / "mav0/cam0/data/1400000000200000000.png";  // line 6
  std::string rows;
  for (int y = 0; y < 480; ++y) rows += '\0' + std::string(752, static_cast<char>(y));
  const std::string prefix = "vins run: error: " + image.string() + ": cannot decode image: ";
  const std::string listed = " (listed at " + (data / "mav0/cam0/data.csv").string() + ":6)\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {png::kPngSignature + png::ihdr(752, 480) + png::chunk("IDAT", png::deflate(rows + rows)) +
           png::chunk("IEND", ""),
       "damaged PNG: its image data does not decode to the 752x480 gray pixels of its header: it "
       "inflates to more than the 361440 bytes of its rows"},
      {png::kPngSignature + png::ihdr(752, 480, 8, 3) + png::chunk("IDAT", png::deflate(rows)) +
           png::chunk("IEND", ""),
       "damaged PNG: a palette image without a palette (PLTE) before its image data (IDAT)"},
      {"\xff\xd8\xff" + std::string(97, '\0') + "\xff\xd9",
       "damaged JPEG: FF 00 at byte 2, which is no marker"},
      {"P5\n752 480\n255\n" + std::string(1000, '\0'), "not a PNG or JPEG image"},
  };
  for (const auto& [bytes, message] : cases) {
    std::ofstream(image, std::ios::binary) << bytes;
    const fs::path err = dir / "stderr.txt";
    const Result r =
        vins::test::run_shell(std::string(VINS_BINARY) + " run --quiet --config " + kSimConfig +
                              " --dataset " + data.string() + " --output " +
                              (dir / "run").string() + " 2> " + err.string() + " > /dev/null");
    EXPECT_EQ(r.code, 14) << message;
    EXPECT_EQ(read_file(err), prefix + message + listed);
  }
  fs::remove_all(dir);
}

}  // namespace
