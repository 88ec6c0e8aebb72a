#include "sketchanim/core/option_check.h"

#include <cstdio>
#include <stdexcept>

namespace sketchanim {

void throwBadOption(const std::string& options, const std::string& field, double value, const std::string& want) {
  char got[32];
  std::snprintf(got, sizeof got, "%.6g", value);
  throw std::invalid_argument(options + "::" + field + " must be " + want + " (got " + got + ")");
}

}  // namespace sketchanim
