// Status and Result: how tether reports failure without exceptions on hot paths.
#pragma once

#include <string>
#include <utility>
#include <variant>

namespace tether {

/// Outcome of an operation. Cheap to copy when ok; carries a human-readable reason otherwise.
/// Messages name the file, line or key they are about, so that they can be shown to a user as is.
class Status {
 public:
  enum class Code {
    kOk = 0,
    kInvalidArgument,   ///< a parameter or input violates the documented contract
    kNotFound,          ///< a file, module or key does not exist
    kIoError,           ///< reading or writing failed
    kParseError,        ///< a file exists but its content is malformed
    kUnsupported,       ///< valid input that this implementation does not handle
    kInsufficientData,  ///< too few points / samples to compute a meaningful result
    kDegenerate,        ///< the problem is ill-conditioned (e.g. a registration along a corridor)
    kEndOfStream,       ///< a source has no more events (not an error)
    kAbiMismatch,       ///< a module was built against an incompatible SDK
    kInternal,          ///< a bug or an unexpected exception
  };

  Status() = default;
  static Status ok() { return Status(); }
  static Status error(Code code, std::string message) { return Status(code, std::move(message)); }

  bool is_ok() const { return code_ == Code::kOk; }
  explicit operator bool() const { return is_ok(); }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }

  /// "parse error: map.pcd: truncated data" style text for logs.
  std::string to_string() const;

 private:
  Status(Code code, std::string message) : code_(code), message_(std::move(message)) {}
  Code code_ = Code::kOk;
  std::string message_;
};

const char* to_string(Status::Code code);

/// A value or the Status that explains why there is none.
template <typename T>
class Result {
 public:
  Result(T value) : data_(std::move(value)) {}         // NOLINT(google-explicit-constructor)
  Result(Status status) : data_(std::move(status)) {}  // NOLINT(google-explicit-constructor)

  bool is_ok() const { return std::holds_alternative<T>(data_); }
  explicit operator bool() const { return is_ok(); }

  /// Precondition: is_ok().
  T& value() & { return std::get<T>(data_); }
  const T& value() const& { return std::get<T>(data_); }
  T&& value() && { return std::get<T>(std::move(data_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  /// Status::ok() when a value is held.
  Status status() const { return is_ok() ? Status::ok() : std::get<Status>(data_); }

 private:
  std::variant<T, Status> data_;
};

}  // namespace tether
