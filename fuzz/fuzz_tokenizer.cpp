// libFuzzer target: the WordPiece tokenizer. The first byte chooses what the rest is: a prompt through
// the shipped text encoder's vocabulary (all-MiniLM-L6-v2's, installed by scripts/install_deps.sh: encode,
// tokens, a padded batch), or a vocab.txt that a sentence is tokenized with.
#include <memory>

#include "fuzz_util.h"
#include "haar/text/minilm.h"
#include "haar/text/tokenizer.h"

namespace {
const haar::WordPieceTokenizer* shipped = nullptr;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  shipped = new haar::WordPieceTokenizer(haar::MiniLMTextEncoder::default_dir() / "vocab.txt");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  return haar::fuzz::expect_haar_errors([&] {
    if (data[0] & 1) {
      const auto path = haar::fuzz::input_file(data + 1, size - 1, "txt");
      const haar::WordPieceTokenizer own(path);
      (void)own.encode("Long wavy hair, with curtain-bangs & 2 clips!");
      (void)own.batch({"short", rest}, 16);
    } else {
      (void)shipped->encode(rest);
      (void)shipped->tokens(rest);
      (void)shipped->batch({rest, "long straight hair"}, 2 + static_cast<int>(data[0] >> 1) % 62);
    }
  });
}
