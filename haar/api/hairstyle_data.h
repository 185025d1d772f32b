#pragma once
// The library's side of a public haar::Hairstyle (not installed): the decoded strands, the head they
// were grown on (shared by every hairstyle of a Generator) and what the files record about the sample.
#include <map>
#include <memory>
#include <string>

#include "haar/diffusion/generate.h"
#include "haar/geometry/head.h"

namespace haar {

struct HairstyleData {
  DecodedHairstyle hair;
  std::shared_ptr<const Head> head;
  std::string prompt;
  std::uint64_t seed = 0;
  std::map<std::string, std::string> metadata;  // written into the files (prompt, seed, cfg, …)
};

}  // namespace haar
