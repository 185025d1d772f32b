#pragma once
// Where haar finds what it ships: data (default head, default model) and the default configs. In order:
// $HAAR_DATA_DIR / $HAAR_CONFIG_DIR when set; an installed tree's share/haar/{data,configs} beside the
// running program's bin/ (`cmake --install`); else the source tree's data/ and configs/.
#include <filesystem>

namespace haar {

std::filesystem::path data_dir();
std::filesystem::path config_dir();
std::filesystem::path default_head_path();
// Pretrained text encoders that scripts/install_deps.sh fetched (one folder each, e.g. all-MiniLM-L6-v2/):
// $HAAR_TEXT_ENCODER_DIR; an installed tree's share/haar/text-encoders; else the source tree's
// .deps/text-encoders.
std::filesystem::path text_encoder_dir();

}  // namespace haar
