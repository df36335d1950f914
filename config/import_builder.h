// The bookkeeping of a config import (config_import.h), shared by the VINS and Kalibr readers:
// which key of which file gave which vins-drt key, the report lines, and the validation of the
// result at the source key. Internal to config/.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "config/config_import.h"
#include "config/yaml_source.h"

namespace vins::config {

class ImportBuilder {
 public:
  explicit ImportBuilder(std::string format);

  /// The Config being filled (camera from the config, other keys at their defaults).
  Config& config() { return out_.config; }

  /// Records that `key` of `file` gave `our_key`: a report line "key = value_text -> our_key
  /// (remark)" under key's top-level key, and the written key's comment.
  void convert(const YamlFile& file, const std::string& key, const std::string& our_key,
               const std::string& value_text, const std::string& remark = "");
  /// A report line under `key` of `file` for a key that is read but not converted as such.
  void note(const YamlFile& file, const std::string& key, const std::string& line);
  /// `our_key`, which the files do not give, is written (with `comment`) at the value set in
  /// config(); `line` goes at the end of the report.
  void set_default(const std::string& our_key, const std::string& comment, const std::string& line);
  /// `our_key` came from `key` of `file` (and is written with that comment) without a report
  /// line of its own.
  void register_source(const std::string& our_key, const YamlFile& file, const std::string& key);
  /// `our_key` is written with `comment` without a report line of its own.
  void write_key(const std::string& our_key, const std::string& comment);

  /// Validates the Config (a rejected value is reported at the key it came from, with the
  /// vins-drt key), then assembles the report over `files` (a top-level key without a line is
  /// "not recognized, not converted") and the header.
  ImportedConfig finish(const std::vector<const YamlFile*>& files);

 private:
  ImportedConfig out_;
  std::map<std::string, std::pair<const YamlFile*, std::string>> sources_;
  std::map<std::pair<const YamlFile*, std::string>, std::vector<std::string>> lines_;
  std::vector<std::string> defaults_;
};

/// "[a, b, c, d]" with the shortest text of each number.
std::string list_text(const Eigen::Vector4d& v);

}  // namespace vins::config
