#pragma once
// spdlog set-up shared by every tool: coloured console on stderr plus an optional log file.
#include <string>

namespace haar {

// level: trace|debug|info|warn|error|off. Throws ConfigError on an unknown level or unwritable file.
void init_logging(const std::string& level = "info", const std::string& log_file = "");

// Names the rank of a data-parallel run in every log line ("[rank 1]"); ranks other than 0 then log
// warnings and errors only, so that one process speaks for the run.
void set_log_rank(int rank);
// Appends a tool's final one-line error to the --log-file, if one is open, so that a background run's log
// says why it stopped (run_app prints the same line on stderr).
void log_error_to_file(const std::string& line);

}  // namespace haar
