#pragma once
// Exception types of haar. Each layer throws its own type carrying enough context (file, key, line)
// for an app to print one line that says what is wrong and how to fix it; apps map them to exit codes
// (haar/core/app.h).
#include <stdexcept>
#include <string>

#include "haar/core/export.h"

namespace haar {

// The base of every haar exception, and what the public API (haar/haar.h) throws. Exported with an
// out-of-line destructor so its type information lives once, in the library: a program catches
// haar::Error thrown from inside a shared libhaar.
struct HAAR_API Error : std::runtime_error {
  using std::runtime_error::runtime_error;
  ~Error() override;
};

// Invalid configuration or command-line value. Apps exit with code 2.
struct ConfigError : Error {
  using Error::Error;
};

// A file that cannot be opened, read or written, or whose content is malformed. Apps exit with code 3.
struct IoError : Error {
  using Error::Error;
};

// Inconsistent shapes or arguments handed to a library function (a caller's bug or bad data).
struct ShapeError : Error {
  using Error::Error;
};

// Another rank of a data-parallel run failed, stopped answering or disagrees with this one. Apps exit with code 5.
struct DistributedError : Error {
  using Error::Error;
};

}  // namespace haar
