/// \file error.hpp
/// \brief The one exception type of fluctus, carrying where a fault happened.
#pragma once

#include <stdexcept>
#include <string>

namespace fluctus {

/// \brief What kind of fault an Error reports; the driver maps it to an exit code.
enum class ErrorKind {
  kConfig,     ///< a bad deck, a bad `--set`, bad command-line usage (exit code 2)
  kNumerical,  ///< a run that went bad: NaN, negative density, CFL violation (exit code 1)
  kIo,         ///< a file that could not be read or written (exit code 1)
  kRuntime,    ///< anything else detected at run time (exit code 1)
};

/// \brief Exception thrown by library code. `where()` names the place: a deck
/// position `deck.toml:12:3`, a cell and step, or a file name. `what()` is the
/// full one-line message `where: message`.
class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, std::string where, const std::string& message)
      : std::runtime_error(where.empty() ? message : where + ": " + message),
        kind_(kind),
        where_(std::move(where)),
        message_(message) {}

  /// \brief A run-time error with no particular place.
  explicit Error(const std::string& message) : Error(ErrorKind::kRuntime, "", message) {}

  [[nodiscard]] ErrorKind kind() const noexcept { return kind_; }
  [[nodiscard]] const std::string& where() const noexcept { return where_; }
  /// \brief The message without the `where:` prefix.
  [[nodiscard]] const std::string& message() const noexcept { return message_; }
  /// \brief True for an error every rank of the run threw together (made by
  /// core::Comm::agree); the driver then reports it once and every rank exits
  /// cleanly. False for an error that may be this rank's alone.
  [[nodiscard]] bool collective() const noexcept { return collective_; }
  /// \brief This error, marked as thrown on every rank.
  [[nodiscard]] Error as_collective() const {
    Error e(*this);
    e.collective_ = true;
    return e;
  }

 private:
  ErrorKind kind_;
  std::string where_;
  std::string message_;
  bool collective_ = false;
};

/// \brief Exit code the driver returns for an error of this kind (0 is success).
[[nodiscard]] constexpr int exit_code(ErrorKind kind) noexcept {
  return kind == ErrorKind::kConfig ? 2 : 1;
}

}  // namespace fluctus
