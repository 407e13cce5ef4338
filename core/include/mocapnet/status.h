// Status: the error type returned across module borders (no exceptions).
//
// A Status is either OK or carries a code and a one-line message that names
// what failed and where (file, line, frame, field). Result<T> holds either a
// value or a non-OK Status. Both are plain values: copy them, return them,
// and check ok() before using the value. Both are [[nodiscard]]: a call
// whose Status or Result is dropped does not compile warning-free. Pass it
// on (MOCAPNET_RETURN_IF_ERROR, MOCAPNET_ASSIGN_OR_RETURN below), handle
// it, or, where a failure changes nothing (a best-effort close), say so
// with IgnoreError() and a comment giving the reason.
//
// Thread safety: immutable after construction; safe to share.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace mocapnet {

class [[nodiscard]] Status {
 public:
  enum class Code {
    kOk = 0,
    kInvalidArgument,  // the caller's input is malformed
    kNotFound,         // a file, key or name does not exist
    kIoError,          // the operating system refused a read or write
    kCorrupt,          // stored data fails validation (checksums, shapes)
    kUnavailable,      // a resource is temporarily not usable
    kResourceExhausted,  // a quota or per-client limit is used up
    kInternal,         // a bug: an invariant was broken
  };

  Status() = default;
  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string m) { return {Code::kInvalidArgument, std::move(m)}; }
  static Status NotFound(std::string m) { return {Code::kNotFound, std::move(m)}; }
  static Status IoError(std::string m) { return {Code::kIoError, std::move(m)}; }
  static Status Corrupt(std::string m) { return {Code::kCorrupt, std::move(m)}; }
  static Status Unavailable(std::string m) { return {Code::kUnavailable, std::move(m)}; }
  static Status ResourceExhausted(std::string m) { return {Code::kResourceExhausted, std::move(m)}; }
  static Status Internal(std::string m) { return {Code::kInternal, std::move(m)}; }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid argument: <message>", or "ok".
  std::string ToString() const;

  // Returns a copy whose message is "<context>: <message>".
  Status WithContext(const std::string& context) const;
  // Drops the status on purpose (see the top of this file).
  void IgnoreError() const {}

 private:
  Status(Code code, std::string message) : code_(code), message_(std::move(message)) {}
  Code code_ = Code::kOk;
  std::string message_;
};

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}            // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {}    // NOLINT: implicit by design

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }
  T& operator*() & { return *value_; }
  const T& operator*() const& { return *value_; }
  // Drops the result on purpose (see the top of this file).
  void IgnoreError() const {}

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace mocapnet

// Returns early from the enclosing function if `expr` yields a non-OK Status.
#define MOCAPNET_RETURN_IF_ERROR(expr)          \
  do {                                          \
    ::mocapnet::Status _mn_status = (expr);     \
    if (!_mn_status.ok()) return _mn_status;    \
  } while (0)

// Evaluates `expr` (a Result<T>): returns its Status from the enclosing
// function if it is not OK, else moves its value into `lhs`, a declaration
// or an assignable expression:
//   MOCAPNET_ASSIGN_OR_RETURN(std::string text, ReadWholeFile(path));
//   MOCAPNET_ASSIGN_OR_RETURN(p.weights[l], f.Float16(name, dims));
// One statement that declares in the enclosing scope (so not the body of
// an unbraced if); `lhs` may not contain a top-level comma.
#define MOCAPNET_ASSIGN_OR_RETURN(lhs, expr) \
  MOCAPNET_ASSIGN_OR_RETURN_IMPL_(MOCAPNET_STATUS_CONCAT_(_mn_result_, __LINE__), lhs, expr)
#define MOCAPNET_ASSIGN_OR_RETURN_IMPL_(result, lhs, expr) \
  auto result = (expr);                                    \
  if (!result.ok()) return result.status();                \
  lhs = std::move(result).value()
#define MOCAPNET_STATUS_CONCAT_(a, b) MOCAPNET_STATUS_CONCAT_INNER_(a, b)
#define MOCAPNET_STATUS_CONCAT_INNER_(a, b) a##b
