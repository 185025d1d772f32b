#pragma once
// Part of haar's public API (haar/haar.h): which haar this is.
#include <string>

#include "haar/core/export.h"

namespace haar {

HAAR_API std::string version();  // the project version, e.g. "0.1.0"

}  // namespace haar
