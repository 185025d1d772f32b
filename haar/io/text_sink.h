#pragma once
// Buffered text output for the text writers: numbers are formatted with std::to_chars (shortest form that
// reads back to the same float, independent of locale) into a block that goes to the stream in large writes.
#include <cstddef>
#include <cstdint>
#include <ostream>
#include <string>
#include <string_view>

namespace haar::io {

class TextSink {
 public:
  explicit TextSink(std::ostream& out);
  TextSink& operator<<(std::string_view s);
  TextSink& operator<<(char c);
  TextSink& operator<<(float v);
  TextSink& operator<<(std::uint64_t v);
  // Sends what is buffered to the stream; call before the stream is committed.
  void flush();

 private:
  void maybe_flush();
  std::ostream& out_;
  std::string buf_;
};

}  // namespace haar::io
