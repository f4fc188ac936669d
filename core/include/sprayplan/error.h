#pragma once
// Errors a user can cause: each carries the exit status of SPEC §7 and one line saying what and
// where. Programmer errors are not reported this way; they are checked by assertions and tests.

#include <stdexcept>
#include <string>

namespace sprayplan {

enum class ErrorKind {
  kUsage = 2,        // bad command line, option value or configuration file
  kInput = 3,        // unreadable or invalid workpiece, gun file or table
  kEnvironment = 4,  // the machine cannot serve: no EGL display, no worker, DDS did not start
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const { return kind_; }
  int exit_status() const { return static_cast<int>(kind_); }

 private:
  ErrorKind kind_;
};

inline Error usage_error(const std::string& m) { return Error(ErrorKind::kUsage, m); }
inline Error input_error(const std::string& m) { return Error(ErrorKind::kInput, m); }
inline Error environment_error(const std::string& m) { return Error(ErrorKind::kEnvironment, m); }

}  // namespace sprayplan
