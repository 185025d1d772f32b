#include "haar/io/text_scan.h"

#include <algorithm>
#include <charconv>
#include <system_error>

namespace haar::io {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

// from_chars rejects the leading '+' that some writers emit.
std::string_view strip_plus(std::string_view t) {
  return t.size() > 1 && t[0] == '+' && t[1] != '-' ? t.substr(1) : t;
}

template <class T>
bool parse_whole(std::string_view token, T& out) {
  token = strip_plus(token);
  if (token.empty()) return false;
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
  return ec == std::errc() && end == token.data() + token.size();
}

}  // namespace

std::string_view TokenScanner::next() {
  while (pos_ < text_.size() && is_space(text_[pos_])) ++pos_;
  const std::size_t begin = pos_;
  while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
  return text_.substr(begin, pos_ - begin);
}

bool parse_float(std::string_view token, float& out) { return parse_whole(token, out); }
bool parse_double(std::string_view token, double& out) { return parse_whole(token, out); }
bool parse_int(std::string_view token, std::int64_t& out) { return parse_whole(token, out); }

std::size_t line_at(std::string_view text, std::size_t offset) {
  offset = std::min(offset, text.size());
  return 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(offset), '\n'));
}

}  // namespace haar::io
