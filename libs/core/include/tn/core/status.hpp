#pragma once
// The one error model of threadneedle: functions that can fail return `tn::Status` or
// `tn::Expected<T>`; the message names the file, field or topic at fault. Exceptions are not used
// across library boundaries (yaml-cpp's and the standard library's are caught at the edge).

#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>

namespace tn {

enum class ErrorCode {
  kOk = 0,
  kInvalidArgument,  ///< Caller gave a bad value (bad config, malformed file, bad CLI number).
  kNotFound,         ///< A file, topic or key that must exist does not.
  kIo,               ///< Reading or writing failed.
  kFailed,           ///< A well-posed computation did not succeed (planning failed, no path).
  kTimeout,          ///< A budget or deadline ran out.
  kCancelled,        ///< Stopped on request.
  kInternal,         ///< A broken invariant: a bug of ours.
};

const char* to_string(ErrorCode code);

namespace detail {
/// True for Eigen dense expressions (vectors, matrices, `.transpose()`, blocks), detected by shape
/// so that this header needs no Eigen include.
template <typename T, typename = void>
struct IsDense : std::false_type {};
template <typename T>
struct IsDense<T,
               std::void_t<typename T::Scalar, decltype(T::RowsAtCompileTime),
                           decltype(std::declval<const T&>().coeff(0, 0)), decltype(std::declval<const T&>().rows())>>
    : std::true_type {};

/// Streams `v`; an Eigen vector as "(x, y, z)" and a matrix as "[(row 0), (row 1), ...]" on one
/// line, not Eigen's column of numbers.
template <typename T>
void put(std::ostream& os, const T& v) {
  if constexpr (IsDense<T>::value) {
    const auto rows = v.rows(), cols = v.cols();
    const bool vector = rows == 1 || cols == 1;
    if (!vector) os << '[';
    for (decltype(v.rows()) r = 0; r < (vector ? 1 : rows); ++r) {
      if (r > 0) os << ", ";
      os << '(';
      const auto n = vector ? rows * cols : cols;
      for (decltype(v.rows()) i = 0; i < n; ++i) {
        if (i > 0) os << ", ";
        os << (vector ? (cols == 1 ? v.coeff(i, 0) : v.coeff(0, i)) : v.coeff(r, i));
      }
      os << ')';
    }
    if (!vector) os << ']';
  } else {
    os << v;
  }
}
}  // namespace detail

/// Concatenates anything streamable into one string: `tn::str("x = ", 3, " m")`. Eigen vectors
/// come out as "(1, 2, 3)" (`detail::put`).
template <typename... Args>
std::string str(const Args&... args) {
  std::ostringstream os;
  (detail::put(os, args), ...);
  return os.str();
}

/// "(x, y, z)": a vector for a message, e.g. `tn::vec_str(goal)`.
template <typename V>
std::string vec_str(const V& v) {
  return str(v);
}

class [[nodiscard]] Status {
 public:
  Status() = default;  ///< OK.
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }
  bool ok() const { return code_ == ErrorCode::kOk; }
  explicit operator bool() const { return ok(); }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }
  /// "invalid argument: <message>", or "ok".
  std::string to_string() const;

  /// Returns this status with `context + ": "` prepended to its message (no-op when OK).
  Status with_context(const std::string& context) const;

 private:
  ErrorCode code_ = ErrorCode::kOk;
  std::string message_;
};

template <typename... Args>
Status Error(ErrorCode code, const Args&... args) {
  return Status(code, str(args...));
}
template <typename... Args>
Status InvalidArgument(const Args&... args) {
  return Status(ErrorCode::kInvalidArgument, str(args...));
}

/// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : value_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Expected(Status status) : status_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    if (status_.ok()) status_ = Status(ErrorCode::kInternal, "Expected constructed from an OK status");
  }

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Status& status() const { return status_; }

  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T& operator*() & { return *value_; }
  const T& operator*() const& { return *value_; }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace tn

/// Propagates a non-OK Status from the current function.
#define TN_RETURN_IF_ERROR(expr)            \
  do {                                      \
    ::tn::Status tn_status_ = (expr);       \
    if (!tn_status_.ok()) return tn_status_; \
  } while (0)
