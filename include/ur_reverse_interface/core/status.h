/**
 * @file status.h
 * @brief A small result type for operations that can refuse their input.
 */
#pragma once

#include <string>
#include <utility>

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief Outcome of an operation that can be refused: success, or failure with a human-readable reason.
 *
 * A successful Status holds an empty string and never allocates, so it is cheap on the streaming hot path.
 */
class [[nodiscard]] Status
{
public:
  /// A successful outcome.
  static Status success()
  {
    return Status();
  }

  /// A failed outcome with the reason to log or report.
  static Status failure(std::string reason)
  {
    return Status(std::move(reason));
  }

  /// True when the operation succeeded.
  bool ok() const
  {
    return ok_;
  }

  /// Why the operation failed; empty on success.
  const std::string& reason() const
  {
    return reason_;
  }

private:
  Status() = default;
  explicit Status(std::string reason) : ok_(false), reason_(std::move(reason))
  {
  }

  bool ok_ = true;
  std::string reason_;
};

}  // namespace core
}  // namespace ur_reverse_interface
