// Minimal command-line flag parsing shared by the armloop binaries.
//
//   Flags flags(argc, argv);             // "--name value" or "--name=value"; "--switch"
//   double rate = flags.number("rate", 1000.0);
//   auto gear = flags.numbers<2>("gear", {1.0, 1.0});   // "--gear 20,20"
//   flags.reject_unknown();              // throws on a flag nobody asked for
//
// Set-up code only: throws std::invalid_argument naming the flag and the bad
// value, so a typo never silently becomes a default.
#pragma once

#include <array>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace armloop::util {

class Flags {
 public:
  Flags(int argc, char** argv) {
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
      if (arg.rfind("--", 0) != 0) throw std::invalid_argument("unexpected argument '" + arg + "'");
      arg = arg.substr(2);
      const auto eq = arg.find('=');
      std::string name = arg, value;
      bool has_value = false;
      if (eq != std::string::npos) {
        name = arg.substr(0, eq);
        value = arg.substr(eq + 1);
        has_value = true;
      } else if (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0) {
        value = argv[++i];
        has_value = true;
      }
      values_[name].push_back(has_value ? value : std::string());
      has_value_[name] = has_value;
    }
  }

  bool has(const std::string& name) const {
    used_.insert(name);
    return values_.count(name) != 0;
  }

  // A switch: present without a value.
  bool flag(const std::string& name) const {
    if (!has(name)) return false;
    if (has_value_.at(name)) {
      throw std::invalid_argument("--" + name + " takes no value");
    }
    return true;
  }

  std::string text(const std::string& name, const std::string& fallback) const {
    if (!has(name)) return fallback;
    return last(name);
  }

  // Every occurrence of a repeatable flag, in order.
  std::vector<std::string> all(const std::string& name) const {
    used_.insert(name);
    auto it = values_.find(name);
    return it == values_.end() ? std::vector<std::string>{} : it->second;
  }

  double number(const std::string& name, double fallback) const {
    if (!has(name)) return fallback;
    return parse_number(name, last(name));
  }

  long integer(const std::string& name, long fallback) const {
    if (!has(name)) return fallback;
    const std::string v = last(name);
    char* end = nullptr;
    const long out = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0') {
      throw std::invalid_argument("--" + name + ": expected an integer, got '" + v + "'");
    }
    return out;
  }

  // A comma-separated list of exactly N numbers.
  template <size_t N>
  std::array<double, N> numbers(const std::string& name, const std::array<double, N>& fallback) const {
    if (!has(name)) return fallback;
    const std::string v = last(name);
    std::vector<std::string> parts;
    std::stringstream ss(v);
    for (std::string part; std::getline(ss, part, ',');) parts.push_back(part);
    if (parts.size() != N) {
      throw std::invalid_argument("--" + name + ": expected " + std::to_string(N) +
                                  " comma-separated values, got '" + v + "'");
    }
    std::array<double, N> out{};
    for (size_t i = 0; i < N; ++i) out[i] = parse_number(name, parts[i]);
    return out;
  }

  // Throws if a flag was given that no accessor asked about.
  void reject_unknown() const {
    for (const auto& [name, _] : values_) {
      if (used_.count(name) == 0) throw std::invalid_argument("unknown flag --" + name);
    }
  }

 private:
  std::string last(const std::string& name) const {
    const std::string& v = values_.at(name).back();
    if (!has_value_.at(name)) throw std::invalid_argument("--" + name + " needs a value");
    return v;
  }

  static double parse_number(const std::string& name, const std::string& v) {
    char* end = nullptr;
    const double out = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0') {
      throw std::invalid_argument("--" + name + ": expected a number, got '" + v + "'");
    }
    return out;
  }

  std::map<std::string, std::vector<std::string>> values_;
  std::map<std::string, bool> has_value_;
  mutable std::set<std::string> used_;
};

}  // namespace armloop::util
