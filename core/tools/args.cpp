#include "args.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace mocapnet::tools {

std::string NumberText(double v) {
  std::ostringstream text;
  text << v;
  return text.str();
}

Args& Args::Option(const std::string& name, int arity, const std::string& defaults, const std::string& help) {
  Spec spec{arity, {}, defaults, help, ""};
  std::istringstream words(defaults);
  for (std::string w; words >> w;) spec.defaults.push_back(w);
  specs_[name] = spec;
  order_.push_back(name);
  return *this;
}

Args& Args::FromEnv(const std::string& name, const std::string& variable) {
  specs_.at(name).env = variable;
  return *this;
}

std::string Args::Label(const std::string& name) const {
  const auto env = from_env_.find(name);
  return env == from_env_.end() ? name : name + " (from $" + env->second + ")";
}

bool Args::ReadEnvironment() {
  for (const auto& [name, spec] : specs_) {
    if (spec.env.empty() || values_.count(name)) continue;
    const char* text = std::getenv(spec.env.c_str());
    if (!text) continue;
    std::vector<std::string> words;
    std::istringstream in(text);
    for (std::string w; in >> w;) words.push_back(w);
    if (spec.arity == 0) {  // a flag: 1/true/yes sets it, 0/false/no or empty leaves it off
      const std::string v = words.empty() ? "" : words[0];
      const bool on = v == "1" || v == "true" || v == "yes", off = v.empty() || v == "0" || v == "false" || v == "no";
      if (!on && !off) {
        status_ = Status::InvalidArgument("$" + spec.env + ": expected 1 or 0 for " + name + ", got '" + text + "'");
        return false;
      }
      if (off) continue;
      words.clear();
    } else if (static_cast<int>(words.size()) != spec.arity) {
      status_ = Status::InvalidArgument("$" + spec.env + ": expected " + std::to_string(spec.arity) +
                                        " value(s) for " + name + ", got '" + text + "'");
      return false;
    }
    values_[name] = words;
    from_env_[name] = spec.env;
  }
  return true;
}

bool Args::Parse(const std::vector<std::string>& argv) {
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--help" || a == "-h") {
      wants_help_ = true;
      return false;
    }
    const bool looks_like_option = (a.rfind("--", 0) == 0 && a.size() > 2) || specs_.count(a);
    if (!looks_like_option) {
      if (static_cast<int>(positional_.size()) >= max_positional_) {
        status_ = Status::InvalidArgument("unexpected argument '" + a + "' (see --help)");
        return false;
      }
      positional_.push_back(a);
      continue;
    }
    const auto spec = specs_.find(a);
    if (spec == specs_.end()) {
      status_ = Status::InvalidArgument("unknown option '" + a + "' (see --help)");
      return false;
    }
    if (values_.count(a)) {
      status_ = Status::InvalidArgument("option '" + a + "' given twice");
      return false;
    }
    std::vector<std::string>& v = values_[a];
    for (int k = 0; k < spec->second.arity; ++k) {
      if (i + 1 >= argv.size()) {
        status_ = Status::InvalidArgument("option '" + a + "' needs " + std::to_string(spec->second.arity) +
                                          " value(s)");
        return false;
      }
      v.push_back(argv[++i]);
    }
  }
  return ReadEnvironment();
}

int Args::ParseOrExit(const std::string& program, const std::vector<std::string>& argv) {
  if (Parse(argv)) return -1;
  if (wants_help_) {
    std::fputs(Help().c_str(), stdout);
    return 0;
  }
  std::fprintf(stderr, "%s: %s\n", program.c_str(), status_.message().c_str());
  return 2;
}

std::string Args::Help() const {
  std::string out = "usage: " + usage_ + "\n\n" + summary_ + "\n\noptions:\n";
  for (const std::string& name : order_) {
    const Spec& s = specs_.at(name);
    std::string line = "  " + name;
    if (s.arity > 0) line += s.arity == 1 ? " V" : " V1 .. V" + std::to_string(s.arity);
    if (line.size() < 26) line.resize(26, ' ');
    else line += "  ";
    line += s.help;
    if (!s.default_text.empty()) line += " (default: " + s.default_text + ")";
    if (!s.env.empty()) line += " [$" + s.env + "]";
    out += line + "\n";
  }
  out += "  --help                  show this help\n";
  return out;
}

std::string Args::Get(const std::string& name, int i) const {
  const auto v = values_.find(name);
  if (v != values_.end() && i < static_cast<int>(v->second.size())) return v->second[i];
  const auto s = specs_.find(name);
  if (s != specs_.end() && i < static_cast<int>(s->second.defaults.size())) return s->second.defaults[i];
  return "";
}

Result<double> Args::Number(const std::string& name, double lo, double hi, int i) const {
  const std::string text = Get(name, i);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || errno != 0 || !std::isfinite(v)) {
    return Status::InvalidArgument(Label(name) + ": expected a number, got '" + text + "'");
  }
  if (v < lo || v > hi) {
    std::ostringstream m;
    m << Label(name) << ": " << v << " is outside [" << lo << ", " << hi << "]";
    return Status::InvalidArgument(m.str());
  }
  return v;
}

Result<int> Args::Integer(const std::string& name, long lo, long hi, int i) const {
  const std::string text = Get(name, i);
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0) {
    return Status::InvalidArgument(Label(name) + ": expected a whole number, got '" + text + "'");
  }
  if (v < lo || v > hi) {
    return Status::InvalidArgument(Label(name) + ": " + text + " is outside [" + std::to_string(lo) + ", " +
                                   std::to_string(hi) + "]");
  }
  return static_cast<int>(v);
}

Result<std::vector<double>> Args::NumberList(const std::string& name, double lo, double hi) const {
  std::vector<double> out;
  std::stringstream list(Get(name));
  for (std::string item; std::getline(list, item, ',');) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) {
      return Status::InvalidArgument(Label(name) + ": '" + item + "' is not a number in [" + std::to_string(lo) + ", " +
                                     std::to_string(hi) + "]");
    }
    out.push_back(v);
  }
  if (out.empty()) return Status::InvalidArgument(Label(name) + ": expected a comma-separated list");
  return out;
}

}  // namespace mocapnet::tools
