#include "haar/io/text_sink.h"

#include <charconv>

namespace haar::io {
namespace {
constexpr std::size_t kBlock = std::size_t{1} << 20;
}

TextSink::TextSink(std::ostream& out) : out_(out) { buf_.reserve(kBlock + 64); }

TextSink& TextSink::operator<<(std::string_view s) {
  buf_.append(s);
  maybe_flush();
  return *this;
}

TextSink& TextSink::operator<<(char c) {
  buf_.push_back(c);
  maybe_flush();
  return *this;
}

TextSink& TextSink::operator<<(float v) {
  char tmp[32];
  const auto res = std::to_chars(tmp, tmp + sizeof tmp, v);
  buf_.append(tmp, res.ptr);
  maybe_flush();
  return *this;
}

TextSink& TextSink::operator<<(std::uint64_t v) {
  char tmp[24];
  const auto res = std::to_chars(tmp, tmp + sizeof tmp, v);
  buf_.append(tmp, res.ptr);
  maybe_flush();
  return *this;
}

void TextSink::maybe_flush() {
  if (buf_.size() >= kBlock) flush();
}

void TextSink::flush() {
  out_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
  buf_.clear();
}

}  // namespace haar::io
