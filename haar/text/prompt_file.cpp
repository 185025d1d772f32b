#include "haar/text/prompt_file.h"

#include <fstream>

#include "haar/core/error.h"

namespace haar {

std::vector<std::string> read_prompt_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path.string() + ": cannot open the prompt file");
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) {
    line.erase(line.find_last_not_of(" \t\r") + 1);
    const auto first = line.find_first_not_of(" \t");
    if (first != std::string::npos && line[first] != '#') out.push_back(line.substr(first));
  }
  if (out.empty()) throw ConfigError(path.string() + ": no prompts (one per line; # starts a comment)");
  return out;
}

}  // namespace haar
