// Expected<T>: the value of an operation that can fail, or the message saying why it failed. The
// project's one error-return shape for input it refuses (files, text formats, options): the
// caller cannot read a value that is not there without checking, and the error travels with the
// result instead of through an out-parameter. The message names what was wrong and where
// ("PATH:LINE: ..."), for a person (README, "No silent wrong answer").
//
// Shaped after C++23 std::expected with the error type fixed to std::string (Debian 12's
// compilers have no <expected>, and Debian 12 packages no tl-expected):
//   Expected<CsvTable> read_csv(const std::string& path) {
//     if (...) return Unexpected(path + ": no header line");
//     return table;
//   }
//   auto table = read_csv(path);
//   if (!table) return fail(table.error());
//   use(*table);
// Expected<void> is the shape of an operation with no value (a write): success or the message.
// Exceptions stay where a failure cannot be handled by the caller at all (a DDS entity that
// cannot be created: DdsError ends the process with its message).
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace ecompass {

// The error of an Expected: `return Unexpected("what was wrong");`
class Unexpected {
 public:
  explicit Unexpected(std::string message) : message_(std::move(message)) {}
  const std::string& message() const& { return message_; }
  std::string&& message() && { return std::move(message_); }

 private:
  std::string message_;
};

// Thrown by value() on an Expected that holds an error (a caller that did not check).
class BadExpectedAccess : public std::logic_error {
 public:
  explicit BadExpectedAccess(const std::string& message)
      : std::logic_error("value of a failed Expected read: " + message) {}
};

template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(const T& value) : v_(std::in_place_index<0>, value) {}        // NOLINT: implicit, as std
  Expected(T&& value) : v_(std::in_place_index<0>, std::move(value)) {}  // NOLINT
  Expected(Unexpected error) : v_(std::in_place_index<1>, std::move(error)) {}  // NOLINT

  bool has_value() const { return v_.index() == 0; }
  explicit operator bool() const { return has_value(); }

  T& value() & {
    check();
    return std::get<0>(v_);
  }
  const T& value() const& {
    check();
    return std::get<0>(v_);
  }
  T&& value() && {
    check();
    return std::get<0>(std::move(v_));
  }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  template <typename U>
  T value_or(U&& fallback) const& {
    return has_value() ? std::get<0>(v_) : static_cast<T>(std::forward<U>(fallback));
  }

  // The message; empty when there is a value.
  const std::string& error() const {
    static const std::string none;
    return has_value() ? none : std::get<1>(v_).message();
  }

 private:
  void check() const {
    if (!has_value()) throw BadExpectedAccess(std::get<1>(v_).message());
  }
  std::variant<T, Unexpected> v_;
};

template <>
class [[nodiscard]] Expected<void> {
 public:
  Expected() = default;
  Expected(Unexpected error) : error_(std::move(error).message()), failed_(true) {}  // NOLINT

  bool has_value() const { return !failed_; }
  explicit operator bool() const { return has_value(); }
  void value() const {
    if (failed_) throw BadExpectedAccess(error_);
  }
  const std::string& error() const { return error_; }

 private:
  std::string error_;
  bool failed_ = false;
};

}  // namespace ecompass
