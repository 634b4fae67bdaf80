// A test's change to one environment variable, undone when the guard leaves scope: the tests of a
// binary share one process environment, so a variable a test sets or clears must be put back
// (its old value, or unset) for the tests after it, on every exit path an ASSERT takes.
#pragma once

#include <cstdlib>
#include <optional>
#include <string>
#include <utility>

namespace ecompass::test {

class ScopedEnv {
 public:
  explicit ScopedEnv(std::string name) : name_(std::move(name)) {
    if (const char* v = std::getenv(name_.c_str())) saved_ = v;
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;
  ~ScopedEnv() { restore(); }

  void set(const std::string& value) { ::setenv(name_.c_str(), value.c_str(), 1); }
  void unset() { ::unsetenv(name_.c_str()); }
  // The value the variable had when the guard was made (or none).
  void restore() {
    if (saved_)
      set(*saved_);
    else
      unset();
  }

 private:
  std::string name_;
  std::optional<std::string> saved_;
};

}  // namespace ecompass::test
