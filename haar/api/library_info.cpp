#include "haar/api/library_info.h"

namespace haar {

std::string version() { return HAAR_VERSION; }

}  // namespace haar
