// A fixture for the config-import tests: a fresh folder per test, files written into it, and
// the one-line ConfigError of an import with that folder shown as DIR.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "config/config_error.h"
#include "config/config_import.h"

namespace vins::test {

class ImportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* test = ::testing::UnitTest::GetInstance();
    dir_ = std::filesystem::temp_directory_path() /
           ("vins_import_test_" + std::to_string(test->random_seed()) + "_" +
            test->current_test_info()->test_suite_name() + "_" + test->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  /// Writes `text` as dir/name; returns the path.
  std::string write(const std::string& name, const std::string& text) const {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  /// The text with `from` (which must occur) replaced by `to`.
  static std::string edited(std::string text, const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    return text;
  }
  /// The message of the ConfigError that `import` throws, the folder written as DIR ("" if
  /// none).
  std::string error_of(const std::function<void()>& import) const {
    try {
      import();
    } catch (const config::ConfigError& e) {
      std::string msg = e.what();
      for (auto at = msg.find(dir_.string()); at != std::string::npos;
           at = msg.find(dir_.string())) {
        msg.replace(at, dir_.string().size(), "DIR");
      }
      return msg;
    }
    return "";
  }
  /// True when `line` is one of the report's lines.
  static bool reports(const config::ImportedConfig& imported, const std::string& line) {
    return std::find(imported.report.begin(), imported.report.end(), line) != imported.report.end();
  }

  std::filesystem::path dir_;
};

}  // namespace vins::test
