#pragma once
// Prompt files for batch generation and evaluation: one prompt per line, blank lines and lines starting
// with '#' skipped.
#include <filesystem>
#include <string>
#include <vector>

namespace haar {

// Throws IoError when the file cannot be opened, ConfigError when it holds no prompt.
std::vector<std::string> read_prompt_file(const std::filesystem::path& path);

}  // namespace haar
