// Error tiers (see STYLE.md): InputError for bad user input at file/user
// boundaries (the CLI prints what() on one line and exits 1); status enums in
// stage Results for solver outcomes; assert() for internal invariants only.
#pragma once
#include <stdexcept>
#include <string>

namespace sketchanim {

/// Bad input: a file that cannot be read or whose content breaks a rule.
/// what() is one line: "<file>: <problem>".
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Builds the one-line message "<file>: <problem>" as an InputError.
inline InputError inputError(const std::string& file, const std::string& problem) {
  return InputError(file.empty() ? problem : file + ": " + problem);
}

}  // namespace sketchanim
