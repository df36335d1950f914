#include "config/import_builder.h"

#include <optional>

#include "config/config_error.h"

namespace vins::config {

ImportBuilder::ImportBuilder(std::string format) {
  out_.format = std::move(format);
  out_.config.camera_source = CameraSource::kConfig;
}

void ImportBuilder::convert(const YamlFile& file, const std::string& key,
                            const std::string& our_key, const std::string& value_text,
                            const std::string& remark) {
  write_key(our_key, key);
  sources_[our_key] = {&file, key};
  std::string line = key + " = " + value_text + " -> " + our_key;
  if (!remark.empty()) line += " (" + remark + ")";
  lines_[{&file, key.substr(0, key.find('.'))}].push_back(line);
}

void ImportBuilder::note(const YamlFile& file, const std::string& key, const std::string& line) {
  lines_[{&file, key}].push_back(line);
}

void ImportBuilder::set_default(const std::string& our_key, const std::string& comment,
                                const std::string& line) {
  write_key(our_key, comment);
  defaults_.push_back(line);
}

void ImportBuilder::register_source(const std::string& our_key, const YamlFile& file,
                                    const std::string& key) {
  write_key(our_key, key);
  sources_[our_key] = {&file, key};
}

void ImportBuilder::write_key(const std::string& our_key, const std::string& comment) {
  out_.yaml.keys[our_key] = comment;
}

ImportedConfig ImportBuilder::finish(const std::vector<const YamlFile*>& files) {
  if (const std::optional<KeyProblem> problem = first_invalid_key(out_.config)) {
    const std::string& our_key = problem->key;
    const auto source = sources_.find(our_key);
    if (source == sources_.end()) {
      throw ConfigError(files.front()->path(), problem->key, problem->message);
    }
    const auto& [file, key] = source->second;
    file->fail(key, problem->message + " (as " + problem->key + ")");
  }
  std::string paths;
  for (const YamlFile* file : files) {
    out_.files.push_back(file->path());
    paths += (paths.empty() ? "" : ", ") + file->path();
    for (const std::string& key : file->top_keys()) {
      const auto lines = lines_.find({file, key});
      if (lines == lines_.end()) {
        out_.report.push_back(key + ": not recognized, not converted (" + file->where(key) + ")");
      } else {
        out_.report.insert(out_.report.end(), lines->second.begin(), lines->second.end());
      }
    }
  }
  out_.report.insert(out_.report.end(), defaults_.begin(), defaults_.end());
  out_.yaml.header = {"# vins-drt configuration converted by `vins import-config` from the " +
                          out_.format + " files",
                      "# " + paths + "; each key's comment names its source.",
                      "# Keys not given take the defaults of config/README.md."};
  return std::move(out_);
}

std::string list_text(const Eigen::Vector4d& v) {
  return "[" + shortest_text(v[0]) + ", " + shortest_text(v[1]) + ", " + shortest_text(v[2]) +
         ", " + shortest_text(v[3]) + "]";
}

}  // namespace vins::config
