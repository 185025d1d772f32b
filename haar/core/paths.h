#pragma once
// Where haar finds what it ships: data (default head, default model) and the default configs. In order:
// $HAAR_DATA_DIR / $HAAR_CONFIG_DIR when set; an installed tree's share/haar/{data,configs} beside the
// running program's bin/ (`cmake --install`); else the source tree's data/ and configs/.
#include <filesystem>

namespace haar {

std::filesystem::path data_dir();
std::filesystem::path config_dir();
std::filesystem::path default_head_path();

}  // namespace haar
