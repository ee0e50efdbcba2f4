// A mutable argc/argv built from strings, as main() receives it
// (argv[0] is the program name).
#pragma once

#include <initializer_list>
#include <string>
#include <vector>

namespace armloop::app::testing {

class Argv {
 public:
  Argv(std::initializer_list<std::string> args) : Argv(std::vector<std::string>(args)) {}
  explicit Argv(const std::vector<std::string>& args) : storage_{"armloop_firmware"} {
    storage_.insert(storage_.end(), args.begin(), args.end());
    for (std::string& s : storage_) pointers_.push_back(s.data());
    pointers_.push_back(nullptr);
  }
  Argv(const Argv&) = delete;
  Argv& operator=(const Argv&) = delete;

  int argc() const { return static_cast<int>(storage_.size()); }
  char** argv() { return pointers_.data(); }

 private:
  std::vector<std::string> storage_;
  std::vector<char*> pointers_;
};

}  // namespace armloop::app::testing
