#include "app/args.h"

#include <cmath>
#include <sstream>

namespace vins::app {

ArgParser::ArgParser(std::string command, std::string summary)
    : command_(std::move(command)), summary_(std::move(summary)) {
  add_flag("help", "print this help and exit");
}

void ArgParser::add_value(const std::string& name, const std::string& metavar,
                          const std::string& help, bool required, bool repeatable) {
  specs_[name] = Spec{metavar, help, true, required, repeatable};
  order_.push_back(name);
}

void ArgParser::add_flag(const std::string& name, const std::string& help) {
  specs_[name] = Spec{"", help, false, false, false};
  order_.push_back(name);
}

bool ArgParser::parse(const std::vector<std::string>& args) {
  values_.clear();
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg.rfind("--", 0) != 0 || arg.size() == 2) {
      throw UsageError("unexpected argument '" + arg + "'");
    }
    std::string name = arg.substr(2);
    std::optional<std::string> inline_value;
    const auto eq = name.find('=');
    if (eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    const auto it = specs_.find(name);
    if (it == specs_.end()) {
      throw UsageError("unknown option '--" + name + "'");
    }
    const Spec& spec = it->second;
    if (!spec.takes_value) {
      if (inline_value) {
        throw UsageError("option '--" + name + "' takes no value");
      }
      if (name == "help") {
        return false;
      }
      values_[name].push_back("1");
      continue;
    }
    std::string value;
    if (inline_value) {
      value = *inline_value;
    } else {
      if (i + 1 >= args.size()) {
        throw UsageError("option '--" + name + "' needs a value (" + spec.metavar + ")");
      }
      value = args[++i];
    }
    // An empty value ('--output ""') is never meant: it would stand for the current folder, or
    // for no file at all.
    if (value.empty()) {
      throw UsageError("option '--" + name + "' needs a non-empty value (" + spec.metavar + ")");
    }
    auto& slot = values_[name];
    if (!slot.empty() && !spec.repeatable) {
      throw UsageError("option '--" + name + "' given more than once");
    }
    slot.push_back(value);
  }
  for (const auto& name : order_) {
    if (specs_.at(name).required && !has(name)) {
      throw UsageError("missing required option '--" + name + "'");
    }
  }
  return true;
}

bool ArgParser::has(const std::string& name) const {
  const auto it = values_.find(name);
  return it != values_.end() && !it->second.empty();
}

std::string ArgParser::get(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  if (it == values_.end() || it->second.empty()) {
    return fallback;
  }
  return it->second.back();
}

std::vector<std::string> ArgParser::get_all(const std::string& name) const {
  const auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

double ArgParser::get_double(const std::string& name, double fallback) const {
  if (!has(name)) {
    return fallback;
  }
  const std::string text = get(name);
  try {
    std::size_t used = 0;
    const double value = std::stod(text, &used);
    if (used == text.size() && std::isfinite(value)) {
      return value;
    }
  } catch (const std::exception&) {
  }
  throw UsageError("option '--" + name + "' expects a number, got '" + text + "'");
}

long long ArgParser::get_int(const std::string& name, long long fallback) const {
  if (!has(name)) {
    return fallback;
  }
  const std::string text = get(name);
  try {
    std::size_t used = 0;
    const long long value = std::stoll(text, &used);
    if (used == text.size()) {
      return value;
    }
  } catch (const std::exception&) {
  }
  throw UsageError("option '--" + name + "' expects an integer, got '" + text + "'");
}

std::string ArgParser::usage() const {
  std::ostringstream out;
  out << "usage: vins " << command_;
  for (const auto& name : order_) {
    const Spec& spec = specs_.at(name);
    if (name == "help") {
      continue;
    }
    std::string item = "--" + name + (spec.takes_value ? " " + spec.metavar : "");
    out << ' ' << (spec.required ? item : "[" + item + "]");
    if (spec.repeatable) {
      out << "...";
    }
  }
  out << "\n\n" << summary_ << "\n\noptions:\n";
  for (const auto& name : order_) {
    const Spec& spec = specs_.at(name);
    std::string left = "  --" + name + (spec.takes_value ? " " + spec.metavar : "");
    if (left.size() < 30) {
      left.resize(30, ' ');
    } else {
      left += "\n" + std::string(30, ' ');
    }
    out << left << spec.help << (spec.required ? " (required)" : "") << '\n';
  }
  return out.str();
}

}  // namespace vins::app
