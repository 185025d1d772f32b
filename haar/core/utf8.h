#pragma once
// UTF-8 validation of text that comes from users (prompts, captions): invalid bytes would otherwise
// reach the JSON and USD writers, which refuse them only after the work is done.
#include <cstddef>
#include <optional>
#include <string>

namespace haar {

// Byte offset of the first byte that does not start or continue a well-formed UTF-8 sequence
// (overlong forms, surrogates and code points above U+10FFFF included), or nullopt when `text` is valid.
std::optional<std::size_t> invalid_utf8_offset(const std::string& text);

}  // namespace haar
