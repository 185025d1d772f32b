#pragma once
// BERT-uncased WordPiece tokenization over a `vocab.txt` (one token per line, id = line number - 1), so a
// vocabulary from Hugging Face and one built here from the captions (write_vocab, `haar_data vocab`) are
// interchangeable. Text is cleaned and split as BERT's uncased basic tokenizer does (control and format
// characters dropped, Unicode lower-casing and accent stripping, punctuation and CJK ideographs as separate
// tokens; the per-character table is generated from the Unicode database, bert_unicode_table.inc), then
// each word is split greedily into the longest vocabulary pieces, continuation pieces spelled `##piece`.
// Ids equal Hugging Face's BertTokenizer's on all-MiniLM-L6-v2's vocabulary (tests/test_minilm.cpp).
#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <unordered_map>
#include <vector>

namespace haar {

struct TokenBatch {
  torch::Tensor ids;   // [B, L] int64, [PAD] after each sequence's [SEP]
  torch::Tensor mask;  // [B, L] bool, true = real token
};

class WordPieceTokenizer {
 public:
  // Throws IoError naming the file when it is missing or empty, repeats a token (or has an empty line:
  // ids would shift) or lacks [PAD], [UNK], [CLS] or [SEP].
  explicit WordPieceTokenizer(const std::filesystem::path& vocab_file);

  // [CLS] pieces… [SEP]. A word longer than 100 characters, or one the pieces cannot spell, is one [UNK].
  std::vector<std::int64_t> encode(const std::string& text) const;
  // The pieces of `text` as strings, without [CLS] and [SEP].
  std::vector<std::string> tokens(const std::string& text) const;
  // Sequences padded to the longest one; longer than max_length (>= 2) they are cut to max_length with
  // their last token replaced by [SEP], so every row still ends like a full sequence.
  TokenBatch batch(const std::vector<std::string>& texts, int max_length) const;

  std::int64_t size() const { return static_cast<std::int64_t>(tokens_.size()); }
  std::int64_t pad_id() const { return pad_; }
  std::int64_t unk_id() const { return unk_; }
  std::int64_t cls_id() const { return cls_; }
  std::int64_t sep_id() const { return sep_; }
  std::int64_t id(const std::string& token) const;  // -1 if absent
  const std::string& token(std::int64_t id) const;   // throws ShapeError outside [0, size())

  // A vocabulary of a corpus: [PAD] [UNK] [CLS] [SEP] [MASK] (ids 0-4), every character seen alone and as
  // `##c` (so every word of the corpus can be spelled), then whole words seen at least min_count times by
  // descending count, ties alphabetical. Same corpus, same file; written atomically.
  static void write_vocab(const std::vector<std::string>& texts, const std::filesystem::path& out, int min_count = 1);

 private:
  std::vector<std::string> tokens_;
  std::unordered_map<std::string, std::int64_t> ids_;
  std::int64_t pad_ = -1, unk_ = -1, cls_ = -1, sep_ = -1;
};

}  // namespace haar
