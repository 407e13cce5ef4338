// A small command-line option parser shared by the mocapnet tools.
//
// Each command declares its options (name, number of values, default, help);
// Parse() rejects unknown options, missing values and repeated options with
// one clear line, and --help prints every option with its default.
// An option may also be read from an environment variable (FromEnv): a
// value on the command line wins, then the variable, then the default;
// errors about a value from the environment name the variable too.
#pragma once

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "mocapnet/status.h"

namespace mocapnet::tools {

// A default as --help shows it, from a core constant: 30, 0.1, 1e-06.
std::string NumberText(double v);

class Args {
 public:
  Args(std::string usage, std::string summary) : usage_(std::move(usage)), summary_(std::move(summary)) {}

  // Declares "--name" taking `arity` values (0 for a flag).
  Args& Option(const std::string& name, int arity, const std::string& defaults, const std::string& help);

  // Lets the environment variable `variable` set option `name` (declared
  // before); its words are the option's values.
  Args& FromEnv(const std::string& name, const std::string& variable);

  // Parses argv-style values. Returns false after printing help (wants_help)
  // or an error (message in status()).
  bool Parse(const std::vector<std::string>& argv);
  bool wants_help() const { return wants_help_; }
  const Status& status() const { return status_; }
  std::string Help() const;
  // Parse(), then what every program does with the outcome: -1 to go on;
  // 0 after printing --help to stdout; 2 after printing
  // "<program>: <message>" to stderr.
  int ParseOrExit(const std::string& program, const std::vector<std::string>& argv);

  bool Has(const std::string& name) const { return values_.count(name) > 0; }
  // The option's i-th value, or its default's i-th word.
  std::string Get(const std::string& name, int i = 0) const;
  // Numeric getters validate the whole text and its range; errors name the option.
  Result<double> Number(const std::string& name, double lo, double hi, int i = 0) const;
  Result<int> Integer(const std::string& name, long lo, long hi, int i = 0) const;
  // The list after an option that takes one comma-separated value.
  Result<std::vector<double>> NumberList(const std::string& name, double lo, double hi) const;
  // Values that did not belong to any option (e.g. file names), if allowed.
  const std::vector<std::string>& positional() const { return positional_; }
  Args& AllowPositional(int max) { max_positional_ = max; return *this; }
  // "--name", or "--name (from $VAR)" when the value came from the
  // environment: how errors name an option, also those checked by the caller.
  std::string Label(const std::string& name) const;

 private:
  struct Spec {
    int arity;
    std::vector<std::string> defaults;
    std::string default_text, help, env;
  };
  bool ReadEnvironment();
  std::string usage_, summary_;
  std::map<std::string, Spec> specs_;
  std::vector<std::string> order_;
  std::map<std::string, std::vector<std::string>> values_;
  std::map<std::string, std::string> from_env_;  // option -> variable it was read from
  std::vector<std::string> positional_;
  int max_positional_ = 0;
  bool wants_help_ = false;
  Status status_;
};

}  // namespace mocapnet::tools
