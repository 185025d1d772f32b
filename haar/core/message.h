#pragma once
// Turning a library's exception text into the one line a tool prints.
#include <cctype>
#include <string>

namespace haar {

// The first line, without trailing space: LibTorch's and c10d's messages carry a backtrace after it.
inline std::string first_line(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
  return line;
}

}  // namespace haar
