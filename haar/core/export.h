#pragma once
// HAAR_API marks the public API (haar/haar.h) that a shared libhaar exports. The library is compiled with
// hidden visibility, so nothing else leaves it: the internal layers stay free to change.
#if defined(__GNUC__) || defined(__clang__)
#define HAAR_API __attribute__((visibility("default")))
#else
#define HAAR_API
#endif
