// Minimal command-line parser shared by the subcommands: documented options, strict errors.
#pragma once

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace vins::app {

/// Bad command line: the caller prints usage and exits with code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Declared options of one subcommand and, after parse(), their values.
class ArgParser {
 public:
  ArgParser(std::string command, std::string summary);

  /// Option taking a value (`--name VALUE` or `--name=VALUE`). Repeatable if `repeatable`.
  void add_value(const std::string& name, const std::string& metavar, const std::string& help,
                 bool required = false, bool repeatable = false);
  /// Option without a value.
  void add_flag(const std::string& name, const std::string& help);

  /// Parses argv (without the program and subcommand names). Throws UsageError.
  /// Returns false if --help was given (usage() should be printed, exit 0).
  bool parse(const std::vector<std::string>& args);

  bool has(const std::string& name) const;
  /// Last value of an option, or `fallback` if absent.
  std::string get(const std::string& name, const std::string& fallback = "") const;
  /// All values of a repeatable option, in order.
  std::vector<std::string> get_all(const std::string& name) const;
  /// Value parsed as a number; throws UsageError naming the option if it is not one.
  double get_double(const std::string& name, double fallback) const;
  long long get_int(const std::string& name, long long fallback) const;

  /// Full help text: synopsis and every option.
  std::string usage() const;

 private:
  struct Spec {
    std::string metavar;
    std::string help;
    bool takes_value = false;
    bool required = false;
    bool repeatable = false;
  };
  std::string command_;
  std::string summary_;
  std::vector<std::string> order_;
  std::map<std::string, Spec> specs_;
  std::map<std::string, std::vector<std::string>> values_;
};

}  // namespace vins::app
