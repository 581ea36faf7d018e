#pragma once
/// @file
/// Errors raised at craneguard's boundaries (files, configuration, public preconditions).
/// Real-time calls never throw; they return a status instead.

#include <sstream>
#include <stdexcept>
#include <string>

namespace craneguard {

/// A file or configuration could not be loaded. The message always names the file (or the
/// configuration key) first, then what is wrong and what was expected.
class LoadError : public std::runtime_error {
 public:
  LoadError(const std::string& where, const std::string& what)
      : std::runtime_error(where + ": " + what), where_(where) {}
  /// The file path (optionally with ":line" or a key) the error is about.
  const std::string& where() const { return where_; }

 private:
  std::string where_;
};

/// A public, non-real-time precondition was violated by the caller.
class ArgumentError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

namespace internal {
template <typename... Args>
std::string Concat(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}
}  // namespace internal

}  // namespace craneguard

/// Throws craneguard::ArgumentError with the streamed values as its message, which users read (the
/// commands and the Python module pass it on): say what is wrong in their terms, not the condition.
#define CG_THROW_UNLESS(cond, ...)                                                          \
  do {                                                                                      \
    if (!(cond))                                                                            \
      throw ::craneguard::ArgumentError(                                                    \
          ::craneguard::internal::Concat(__VA_ARGS__));                                    \
  } while (false)

/// Always-on invariant check: aborts with file and line. For bugs, never for user input.
#define CG_DEMAND(cond)                                                                   \
  do {                                                                                    \
    if (!(cond)) ::craneguard::internal::AbortOnFailedDemand(#cond, __FILE__, __LINE__); \
  } while (false)

namespace craneguard::internal {
[[noreturn]] void AbortOnFailedDemand(const char* condition, const char* file, int line) noexcept;
}
