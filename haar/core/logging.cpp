#include "haar/core/logging.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <vector>

#include "haar/core/error.h"

namespace haar {

namespace {
// The --log-file alone, for the error line that run_app prints outside the logger.
std::shared_ptr<spdlog::logger>& file_logger() {
  static std::shared_ptr<spdlog::logger> logger;
  return logger;
}
}  // namespace

void init_logging(const std::string& level, const std::string& log_file) {
  const spdlog::level::level_enum lvl = spdlog::level::from_str(level);
  // from_str maps anything unknown to "off"; only accept that when it was asked for.
  if (lvl == spdlog::level::off && level != "off")
    throw ConfigError("--log-level: unknown level '" + level + "' (use trace, debug, info, warn, error or off)");
  std::vector<spdlog::sink_ptr> sinks;
  sinks.push_back(std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  file_logger().reset();
  if (!log_file.empty()) {
    try {
      sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(log_file, false));
    } catch (const spdlog::spdlog_ex& e) {
      throw ConfigError("--log-file: cannot open '" + log_file + "': " + e.what());
    }
    // Shares the file sink, whose format the main logger's set_pattern below sets.
    file_logger() = std::make_shared<spdlog::logger>("haar-file", sinks.back());
  }
  auto logger = std::make_shared<spdlog::logger>("haar", sinks.begin(), sinks.end());
  logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  logger->set_level(lvl);
  // Info and above reach the file as they are logged: a run killed mid-training keeps its log up to the kill,
  // and `tail -f` on --log-file follows a background run. Log lines come seconds apart, so this costs nothing.
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

void set_log_rank(int rank) {
  const std::string pattern = "[%H:%M:%S.%e] [rank " + std::to_string(rank) + "] [%^%l%$] %v";
  spdlog::default_logger()->set_pattern(pattern);
  if (file_logger()) file_logger()->set_pattern(pattern);
  if (rank != 0 && spdlog::default_logger()->level() < spdlog::level::warn) spdlog::default_logger()->set_level(spdlog::level::warn);
}

void log_error_to_file(const std::string& line) {
  if (!file_logger()) return;
  file_logger()->error(line);
  file_logger()->flush();
}

}  // namespace haar
