#include "haar/core/error.h"

namespace haar {

Error::~Error() = default;

}  // namespace haar
