#pragma once
// Where haar finds what it ships: data (default head, default model) in $HAAR_DATA_DIR when set, else the
// source tree's data/; the default configs in $HAAR_CONFIG_DIR when set, else the source tree's configs/.
#include <filesystem>

namespace haar {

std::filesystem::path data_dir();
std::filesystem::path config_dir();
std::filesystem::path default_head_path();

}  // namespace haar
