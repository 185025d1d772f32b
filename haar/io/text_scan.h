#pragma once
// Tokenising and number parsing for the text formats (ascii PLY, OBJ) straight from the in-memory file:
// std::from_chars, no streams or locales, so parsing runs at memory speed and "1.5" means the same
// everywhere.
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace haar::io {

// Whitespace-separated tokens of a text (spaces, tabs, CR and LF all separate).
class TokenScanner {
 public:
  explicit TokenScanner(std::string_view text) : text_(text) {}
  // The next token, or an empty view at the end.
  std::string_view next();
  // Offset in the text of the next unread character.
  std::size_t offset() const { return pos_; }
  std::size_t remaining() const { return text_.size() - pos_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
};

// Whole-token parses; false on anything else, including a value out of the type's range. NaN and Inf
// parse (callers reject them with a message that says so).
bool parse_float(std::string_view token, float& out);
bool parse_double(std::string_view token, double& out);
bool parse_int(std::string_view token, std::int64_t& out);

// 1-based line of byte `offset` in `text`; used only to build error messages.
std::size_t line_at(std::string_view text, std::size_t offset);

}  // namespace haar::io
