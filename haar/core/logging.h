#pragma once
// spdlog set-up shared by every tool: coloured console on stderr plus an optional log file.
#include <string>

namespace haar {

// level: trace|debug|info|warn|error|off. Throws ConfigError on an unknown level or unwritable file.
void init_logging(const std::string& level = "info", const std::string& log_file = "");

}  // namespace haar
