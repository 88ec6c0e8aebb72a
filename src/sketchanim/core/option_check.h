// The one way an Options::check() reports a field out of range.
#pragma once
#include <string>

namespace sketchanim {

/// Throws std::invalid_argument("<options>::<field> must be <want> (got
/// <value>)"), e.g. "MeshOptions::spacingFactor must be > 0 (got -1)".
[[noreturn]] void throwBadOption(const std::string& options, const std::string& field, double value,
                                 const std::string& want);

}  // namespace sketchanim
