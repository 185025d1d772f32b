#pragma once
// Files of a generated hairstyle, as haar_sample and haar_edit write them under one stem:
//   <stem>.<fmt>         dense strands in each requested strand format (data, hair, ply, obj, usda, …)
//   <stem>_guides.ply    the guide strands (one per guide texel)
//   <stem>_latent.safetensors   the guide latent map (`latents` [C,P,P] raw VAE latents, `mask` [P,P]);
//                        haar_edit reads it back
//   <stem>.png           front, side and back renders
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "haar/geometry/head.h"
#include "haar/geometry/strands.h"
#include "haar/models/latent_map.h"
#include "haar/render/image.h"

namespace haar {

// "data,hair,ply" → {"data", "hair", "ply"}; ConfigError naming an unknown one. "png" is a format too.
std::vector<std::string> parse_output_formats(const std::string& list);

// Three views of a hairstyle on the head, side by side, labelled.
Image hairstyle_preview(const Strands& hair, const Head& head, int size, const std::string& label);

// Writes every file above (each atomically). Returns the paths written.
std::vector<std::filesystem::path> write_hairstyle_files(const std::filesystem::path& stem, const Strands& dense,
                                                         const Strands& guides, const LatentMap& latents, const Head& head,
                                                         const std::vector<std::string>& formats,
                                                         const std::map<std::string, std::string>& metadata);

LatentMap read_latent_file(const std::filesystem::path& path);

}  // namespace haar
