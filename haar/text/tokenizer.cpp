#include "haar/text/tokenizer.h"

#include <spdlog/spdlog.h>

#include <torch/torch.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <unordered_set>

#include "haar/core/atomic_file.h"
#include "haar/core/error.h"

namespace haar {
namespace {

namespace fs = std::filesystem;

// BERT's limit: longer "words" are almost always URLs, hashes or garbage, and matching them costs O(n^2).
constexpr std::size_t kMaxWordChars = 100;

const char* const kSpecialTokens[] = {"[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]"};

// Length of the well-formed UTF-8 sequence at s[i], or 0. Overlong forms and surrogates count as
// malformed so that a character has one spelling and vocabulary lookups cannot be fooled by a variant.
std::size_t utf8_length(const std::string& s, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = byte(i);
  if (c < 0x80) return 1;
  std::size_t n;
  unsigned char lo = 0x80, hi = 0xBF;  // allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (byte(i + 1) < lo || byte(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
  return n;
}

std::uint32_t decode_utf8(const std::string& s, std::size_t i, std::size_t n) {
  const auto byte = [&](std::size_t k) { return static_cast<std::uint32_t>(static_cast<unsigned char>(s[i + k])); };
  if (n == 2) return ((byte(0) & 0x1F) << 6) | (byte(1) & 0x3F);
  if (n == 3) return ((byte(0) & 0x0F) << 12) | ((byte(1) & 0x3F) << 6) | (byte(2) & 0x3F);
  return ((byte(0) & 0x07) << 18) | ((byte(1) & 0x3F) << 12) | ((byte(2) & 0x3F) << 6) | (byte(3) & 0x3F);
}

struct BertRange {
  std::uint32_t first, last;
  std::uint8_t kind;  // BertKind
  std::int32_t delta;
  std::int16_t string;
};
enum BertKind : std::uint8_t { kDrop = 0, kSpace = 1, kIsolate = 2, kKeep = 3 };
#include "haar/text/bert_unicode_table.inc"

void append_utf8(std::uint32_t cp, std::string& out) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

// What BERT's uncased basic tokenizer makes of one code point (bert_unicode_table.inc): its kind, and the
// text it stands for after NFC, lower-casing, NFD and dropping combining marks, appended to `out`.
BertKind bert_char(std::uint32_t cp, std::string& out) {
  if (cp >= 0xAC00 && cp <= 0xD7A3) {  // a Hangul syllable: NFD spells it as its two or three jamo
    const std::uint32_t s = cp - 0xAC00;
    append_utf8(0x1100 + s / 588, out);
    append_utf8(0x1161 + (s % 588) / 28, out);
    if (s % 28 != 0) append_utf8(0x11A7 + s % 28, out);
    return kKeep;
  }
  const auto it = std::upper_bound(std::begin(kBertRanges), std::end(kBertRanges), cp,
                                   [](std::uint32_t c, const BertRange& r) { return c < r.first; });
  if (it == std::begin(kBertRanges) || cp > std::prev(it)->last) return kDrop;  // surrogates: not valid UTF-8 anyway
  const BertRange& r = *std::prev(it);
  const auto kind = static_cast<BertKind>(r.kind);
  if (kind == kDrop || kind == kSpace) return kind;
  if (r.string >= 0)
    out += kBertStrings[r.string];
  else
    append_utf8(static_cast<std::uint32_t>(static_cast<std::int64_t>(cp) + r.delta), out);
  return kind;
}

// BERT's uncased basic tokenizer (Hugging Face's BasicTokenizer, do_lower_case): control and format
// characters dropped, whitespace splits, punctuation and CJK ideographs become words of their own, letters
// are lower-cased and stripped of accents. One difference: Greek final sigma is not special-cased (Σ at a
// word's end becomes σ, where Python's lower() gives ς).
std::vector<std::string> basic_tokenize(const std::string& text) {
  std::vector<std::string> words;
  std::string word, piece;
  const auto flush = [&] {
    if (!word.empty()) words.push_back(std::move(word));
    word.clear();
  };
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = utf8_length(text, i);
    if (n == 0) {  // a stray byte is dropped, as BERT drops the U+FFFD it decodes to
      ++i;
      continue;
    }
    const std::uint32_t cp = n == 1 ? static_cast<unsigned char>(text[i]) : decode_utf8(text, i, n);
    i += n;
    piece.clear();
    switch (bert_char(cp, piece)) {
      case kDrop: break;
      case kSpace: flush(); break;
      case kIsolate:
        flush();
        if (!piece.empty()) words.push_back(piece);
        break;
      case kKeep: word += piece; break;
    }
  }
  flush();
  return words;
}

// Byte offsets of the characters of a cleaned word, plus its size.
std::vector<std::size_t> char_starts(const std::string& word) {
  std::vector<std::size_t> starts;
  for (std::size_t i = 0; i < word.size(); i += std::max<std::size_t>(1, utf8_length(word, i))) starts.push_back(i);
  starts.push_back(word.size());
  return starts;
}

void append_wordpieces(const std::unordered_map<std::string, std::int64_t>& vocab, std::int64_t unk,
                       const std::string& word, std::vector<std::int64_t>& out) {
  const std::vector<std::size_t> starts = char_starts(word);
  const std::size_t chars = starts.size() - 1;
  if (chars > kMaxWordChars) {
    out.push_back(unk);
    return;
  }
  const std::size_t first = out.size();
  std::string piece;
  for (std::size_t s = 0; s < chars;) {
    std::size_t e = chars;
    std::int64_t found = -1;
    for (; e > s; --e) {
      piece.assign(s > 0 ? "##" : "");
      piece.append(word, starts[s], starts[e] - starts[s]);
      if (const auto it = vocab.find(piece); it != vocab.end()) {
        found = it->second;
        break;
      }
    }
    if (found < 0) {  // BERT gives up on the whole word rather than keep a half-spelled prefix
      out.resize(first);
      out.push_back(unk);
      return;
    }
    out.push_back(found);
    s = e;
  }
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

}  // namespace

WordPieceTokenizer::WordPieceTokenizer(const fs::path& vocab_file) {
  const std::string name = vocab_file.string();
  const std::string hint = " (build one with `haar_data vocab DATASET.h5 -o vocab.txt`)";
  std::error_code ec;
  if (!fs::exists(vocab_file, ec)) throw IoError(name + ": vocabulary file not found" + hint);
  if (fs::is_directory(vocab_file, ec)) throw IoError(name + ": is a directory, not a vocab.txt");
  std::ifstream in(vocab_file, std::ios::binary);
  if (!in) throw IoError(name + ": cannot open vocabulary file");
  std::string line;
  for (std::size_t line_no = 1; std::getline(in, line); ++line_no) {
    std::string tok = trim(line);
    if (tok.empty())
      throw IoError(name + ":" + std::to_string(line_no) +
                    ": empty line (each line is one token and its line number its id; remove the line)");
    const auto [it, inserted] = ids_.emplace(tok, static_cast<std::int64_t>(tokens_.size()));
    if (!inserted)
      throw IoError(name + ":" + std::to_string(line_no) + ": duplicate token '" + tok + "' (first on line " +
                    std::to_string(it->second + 1) + ")");
    tokens_.push_back(std::move(tok));
  }
  if (in.bad()) throw IoError(name + ": read error");
  if (tokens_.empty()) throw IoError(name + ": vocabulary file is empty" + hint);
  std::string missing;
  for (const char* special : {"[PAD]", "[UNK]", "[CLS]", "[SEP]"})
    if (!ids_.count(special)) missing += std::string(missing.empty() ? "" : ", ") + special;
  if (!missing.empty())
    throw IoError(name + ": missing special token(s) " + missing + " (a BERT vocab.txt needs [PAD], [UNK], [CLS], [SEP])");
  pad_ = ids_.at("[PAD]");
  unk_ = ids_.at("[UNK]");
  cls_ = ids_.at("[CLS]");
  sep_ = ids_.at("[SEP]");
}

std::vector<std::int64_t> WordPieceTokenizer::encode(const std::string& text) const {
  std::vector<std::int64_t> out{cls_};
  for (const std::string& word : basic_tokenize(text)) append_wordpieces(ids_, unk_, word, out);
  out.push_back(sep_);
  return out;
}

std::vector<std::string> WordPieceTokenizer::tokens(const std::string& text) const {
  // Ids map back to their pieces one to one (duplicates are rejected on load), so this is exact.
  const std::vector<std::int64_t> ids = encode(text);
  std::vector<std::string> out;
  out.reserve(ids.size() - 2);
  for (std::size_t k = 1; k + 1 < ids.size(); ++k) out.push_back(tokens_[static_cast<std::size_t>(ids[k])]);
  return out;
}

TokenBatch WordPieceTokenizer::batch(const std::vector<std::string>& texts, int max_length) const {
  if (max_length < 2)
    throw ShapeError("WordPieceTokenizer::batch: max_length " + std::to_string(max_length) +
                     " leaves no room for [CLS] and [SEP]; use at least 2");
  std::vector<std::vector<std::int64_t>> seqs;
  seqs.reserve(texts.size());
  std::size_t longest = 0;
  for (const std::string& t : texts) {
    std::vector<std::int64_t> ids = encode(t);
    if (ids.size() > static_cast<std::size_t>(max_length)) {
      spdlog::warn("a text of {} tokens is cut to the text encoder's limit of {} tokens: \"{}…\"", ids.size(), max_length,
                   t.substr(0, 40));
      ids.resize(static_cast<std::size_t>(max_length));
      ids.back() = sep_;
    }
    longest = std::max(longest, ids.size());
    seqs.push_back(std::move(ids));
  }
  const auto B = static_cast<std::int64_t>(seqs.size()), L = static_cast<std::int64_t>(longest);
  TokenBatch out{torch::full({B, L}, pad_, torch::kInt64), torch::zeros({B, L}, torch::kBool)};
  auto ids = out.ids.accessor<std::int64_t, 2>();
  auto mask = out.mask.accessor<bool, 2>();
  for (std::int64_t b = 0; b < B; ++b) {
    const auto& seq = seqs[static_cast<std::size_t>(b)];
    for (std::size_t k = 0; k < seq.size(); ++k) {
      ids[b][static_cast<std::int64_t>(k)] = seq[k];
      mask[b][static_cast<std::int64_t>(k)] = true;
    }
  }
  return out;
}

std::int64_t WordPieceTokenizer::id(const std::string& token) const {
  const auto it = ids_.find(token);
  return it == ids_.end() ? -1 : it->second;
}

const std::string& WordPieceTokenizer::token(std::int64_t id) const {
  if (id < 0 || id >= size())
    throw ShapeError("WordPieceTokenizer::token: id " + std::to_string(id) + " outside the vocabulary [0, " +
                     std::to_string(size()) + ")");
  return tokens_[static_cast<std::size_t>(id)];
}

void WordPieceTokenizer::write_vocab(const std::vector<std::string>& texts, const fs::path& out, int min_count) {
  if (min_count < 1)
    throw ShapeError("WordPieceTokenizer::write_vocab: min_count " + std::to_string(min_count) + " must be at least 1");
  std::map<std::string, std::int64_t> counts;
  std::set<std::string> chars;  // ordered: the file must not depend on hash order
  for (const std::string& text : texts)
    for (const std::string& word : basic_tokenize(text)) {
      ++counts[word];
      const std::vector<std::size_t> starts = char_starts(word);
      for (std::size_t k = 0; k + 1 < starts.size(); ++k) chars.insert(word.substr(starts[k], starts[k + 1] - starts[k]));
    }

  std::vector<std::string> vocab;
  std::unordered_set<std::string> seen;
  const auto add = [&](std::string t) {
    if (seen.insert(t).second) vocab.push_back(std::move(t));
  };
  for (const char* special : kSpecialTokens) add(special);
  for (const std::string& c : chars) add(c);
  for (const std::string& c : chars) add("##" + c);

  std::vector<std::pair<std::string, std::int64_t>> words;
  for (const auto& [word, count] : counts)
    if (count >= min_count && char_starts(word).size() - 1 <= kMaxWordChars) words.emplace_back(word, count);
  std::stable_sort(words.begin(), words.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  for (auto& w : words) add(std::move(w.first));  // single characters are already in; add skips them

  write_file_atomic(out, [&](std::ostream& os) {
    for (const std::string& t : vocab) os << t << '\n';
  });
}

}  // namespace haar
