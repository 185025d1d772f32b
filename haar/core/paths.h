#pragma once
// Where haar finds its shipped data (default head, configs' defaults): $HAAR_DATA_DIR when set, else
// the source tree's data/ recorded at build time.
#include <filesystem>

namespace haar {

std::filesystem::path data_dir();
std::filesystem::path default_head_path();

}  // namespace haar
