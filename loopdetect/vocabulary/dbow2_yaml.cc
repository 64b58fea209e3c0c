// DBoW2 vocabulary files (TemplatedVocabulary::save / load through cv::FileStorage), .yml or
// gzip-compressed .yml.gz:
//   vocabulary:
//     k, L, scoringType, weightingType      (ints; DBoW2 enum values)
//     nodes: [ { nodeId, parentId, weight, descriptor } ... ]   (root 0 not listed; ids 1..N)
//     words: [ { wordId, nodeId } ... ]                          (ids 0..W-1)
// `descriptor` is FORB::toString: the 32 bytes as decimal integers, each followed by a space.
// DBoW2 adds each node to its parent's children in the order of the `nodes` list, and breaks
// distance ties towards the first child, so the importer keeps that order.
//
// Files are read whole (gzip detected by its magic and inflated with zlib, whatever the name) and
// parsed from memory; writes format in memory and go through WriteFileAtomically.
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <new>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <string>
#include <vector>

#include "loopdetect/core/file_util.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect::internal {
namespace {

constexpr int kMaxBranching = 65535;  // child counts are 16-bit
constexpr int kMaxLevels = 254;       // depths are 8-bit
// Refuse to inflate beyond this (a gzip bomb must not exhaust memory): 4 GiB at most, and at most
// 64 times the compressed size above 64 MiB. DBoW2 text compresses 4-6 times; a bomb (a 1 KiB
// member of zeros per MiB, repeated) would otherwise turn a 4 MiB file into 4 GiB.
constexpr std::size_t kMaxInflatedBytes = std::size_t{4} << 30;
constexpr std::size_t kMaxInflationRatio = 64;
constexpr std::size_t kAlwaysAllowedBytes = std::size_t{64} << 20;

std::size_t InflationLimit(std::size_t compressed) {
  if (compressed > kMaxInflatedBytes / kMaxInflationRatio) return kMaxInflatedBytes;
  return std::max(kAlwaysAllowedBytes, compressed * kMaxInflationRatio);
}

bool IsGzip(const std::string& data) {
  return data.size() >= 2 && static_cast<unsigned char>(data[0]) == 0x1f && static_cast<unsigned char>(data[1]) == 0x8b;
}

// Inflates every gzip member of `data`.
std::string Gunzip(const std::string& data, const std::string& path) {
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 16) != Z_OK) throw FormatError(path + ": cannot initialise zlib");
  std::string out;
  const std::size_t limit = InflationLimit(data.size());
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  std::size_t consumed = 0;
  int status = Z_OK;
  while (true) {
    if (zs.avail_in == 0 && consumed < data.size()) {
      const std::size_t chunk = std::min<std::size_t>(data.size() - consumed, 1u << 30);
      zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data() + consumed));
      zs.avail_in = static_cast<uInt>(chunk);
      consumed += chunk;
    }
    if (out.size() >= limit) {
      inflateEnd(&zs);
      throw FormatError(path + ": gzip content inflates to more than " + std::to_string(limit >> 20) + " MiB (" +
                        std::to_string(data.size()) + " bytes compressed); refusing to load it");
    }
    const std::size_t grow = std::min<std::size_t>({std::max<std::size_t>(out.size(), 1u << 16), 1u << 26, limit - out.size()});
    const std::size_t old_size = out.size();
    out.resize(old_size + grow);
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + old_size);
    zs.avail_out = static_cast<uInt>(grow);
    status = inflate(&zs, Z_NO_FLUSH);
    out.resize(out.size() - zs.avail_out);
    if (status == Z_STREAM_END) {
      // Another gzip member may follow (concatenated .gz files are valid gzip).
      const std::size_t rest = zs.avail_in + (data.size() - consumed);
      if (rest == 0) break;
      const char* next = data.data() + (data.size() - rest);
      if (rest < 2 || static_cast<unsigned char>(next[0]) != 0x1f || static_cast<unsigned char>(next[1]) != 0x8b) {
        inflateEnd(&zs);
        throw FormatError(path + ": unexpected data after the end of the gzip stream (corrupt file)");
      }
      inflateReset(&zs);
      continue;
    }
    if (status == Z_BUF_ERROR && zs.avail_in == 0 && consumed == data.size()) {
      inflateEnd(&zs);
      throw FormatError(path + ": truncated gzip file");
    }
    if (status != Z_OK && status != Z_BUF_ERROR) {
      const std::string what = zs.msg ? zs.msg : "error " + std::to_string(status);
      inflateEnd(&zs);
      throw FormatError(path + ": corrupt gzip data (" + what + ")");
    }
  }
  inflateEnd(&zs);
  return out;
}

std::string Gzip(const std::string& data, const std::string& path) {
  if (data.size() > std::numeric_limits<uInt>::max()) throw IoError(path + ": too large to gzip in one piece");
  z_stream zs{};
  // Level 1: 5x faster than zlib's default 6 on vocabulary text for ~15% more bytes (measured on
  // a 27 MB file: 0.5 s vs 2.6 s); any level reads back the same.
  if (deflateInit2(&zs, Z_BEST_SPEED, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw IoError(path + ": cannot initialise zlib");
  std::string out(deflateBound(&zs, static_cast<uLong>(data.size())), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  const int status = deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  if (status != Z_STREAM_END) throw IoError(path + ": gzip compression failed");
  return out;
}

// The white-space delimited token at `p` (at most 24 characters) for messages.
std::string Token(const char* p) {
  std::size_t n = 0;
  while (p[n] != '\0' && p[n] != ' ' && p[n] != '\t' && p[n] != '\r' && p[n] != '\n' && n < 24) ++n;
  return std::string(p, n);
}

// Typed access to the keys of a DBoW2 map, failing with the file and the key's location.
class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {}

  [[noreturn]] void Fail(const std::string& where, const std::string& what) const {
    throw FormatError(path_ + ": DBoW2 vocabulary: " + (where.empty() ? "" : where + ": ") + what);
  }

  cv::FileNode Key(const cv::FileNode& map, const char* key, const std::string& where) const {
    const cv::FileNode node = map[key];
    if (node.empty() || node.isNone()) Fail(where, std::string("missing key '") + key + "'");
    return node;
  }

  long long Int(const cv::FileNode& map, const char* key, const std::string& where, long long min,
                long long max) const {
    const cv::FileNode node = Key(map, key, where);
    if (!node.isInt()) Fail(where, std::string("'") + key + "' is not an integer");
    const long long value = static_cast<int>(node);
    if (value < min || value > max)
      Fail(where, std::string("'") + key + "' = " + std::to_string(value) + " out of range " + std::to_string(min) +
                      ".." + std::to_string(max));
    return value;
  }

  double Real(const cv::FileNode& map, const char* key, const std::string& where) const {
    const cv::FileNode node = Key(map, key, where);
    if (!node.isReal() && !node.isInt()) Fail(where, std::string("'") + key + "' is not a number");
    const double value = static_cast<double>(node);
    if (!std::isfinite(value)) Fail(where, std::string("'") + key + "' is not finite");
    return value;
  }

  cv::FileNode Seq(const cv::FileNode& map, const char* key, const std::string& where) const {
    const cv::FileNode node = Key(map, key, where);
    if (!node.isSeq()) Fail(where, std::string("'") + key + "' is not a sequence");
    return node;
  }

  // FORB::fromString, strictly: exactly 32 integers 0..255 separated by white space.
  Descriptor256 Descriptor(const cv::FileNode& map, const std::string& where) const {
    const cv::FileNode node = Key(map, "descriptor", where);
    if (!node.isString())
      Fail(
          where,
          "'descriptor' is not a string of 32 byte values (only 256-bit binary descriptors such as ORB are supported)");
    const std::string text = static_cast<std::string>(node);
    std::uint8_t bytes[Descriptor256::kBytes];
    const char* p = text.c_str();
    auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
    int count = 0;
    while (true) {
      while (blank(*p)) ++p;
      if (*p == '\0') break;
      const char* start = p;
      unsigned v = 0;
      for (; *p >= '0' && *p <= '9'; ++p) v = std::min(v * 10 + static_cast<unsigned>(*p - '0'), 256u);
      if (p == start || (*p != '\0' && !blank(*p)))
        Fail(where, "descriptor value '" + Token(start) +
                        "' is not an integer 0..255 (only 256-bit binary descriptors such as ORB are supported)");
      if (v > 255) Fail(where, "descriptor value " + std::string(start, p) + " out of range 0..255");
      if (count == Descriptor256::kBytes)
        Fail(where,
             "descriptor has more than 32 byte values (only 256-bit binary descriptors such as ORB are supported)");
      bytes[count++] = static_cast<std::uint8_t>(v);
    }
    if (count != Descriptor256::kBytes)
      Fail(where, "descriptor has " + std::to_string(count) +
                      " byte values, expected 32 (only 256-bit binary descriptors such as ORB are supported)");
    return Descriptor256::FromBytes(bytes);
  }

 private:
  const std::string& path_;
};

// OpenCV 4.6's YAML parser never returns on some malformed text: once the first top-level
// collection ends before the end of the text, it moves 3 characters on and, at a '-' that does
// not start "---", loops forever (found by fuzz_vocabulary_dbow2; e.g. "%YAML:1.0\n - 1\nx  -\n ").
// A DBoW2 file is one block mapping that starts at column 0 ("vocabulary:") and runs to the end,
// with no document markers after it, so text of any other shape is refused before OpenCV sees
// it: then its top-level mapping can only end at the end of the text (or with an error).
void CheckDocumentShape(const std::string& text, const std::string& path) {
  auto fail = [&](std::size_t line, const std::string& what) {
    throw FormatError(path + ":" + std::to_string(line) + ": DBoW2 vocabulary: " + what);
  };
  const std::size_t nul = text.find('\0');
  if (nul != std::string::npos)
    fail(1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(nul), '\n')),
         "NUL byte in a YAML file");
  bool content = false, document_start = false;
  std::size_t line_number = 0;
  for (std::size_t begin = 0; begin < text.size();) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(begin, end - begin);
    begin = end + 1;
    ++line_number;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (!content) {
      if (first == std::string::npos || line[first] == '#') continue;  // blank or comment
      if (first == 0 && line[0] == '%') continue;                        // directive (%YAML:1.0)
      if (line.compare(0, 3, "---") == 0 && !document_start) {
        const std::size_t rest = line.find_first_not_of(" \t\r", 3);
        if (rest != std::string::npos && line[rest] != '#') fail(line_number, "content on the '---' line");
        document_start = true;
        continue;
      }
      const char c = line[0];
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '"' || c == '\''))
        fail(line_number, "expected a mapping at column 0 (\"vocabulary:\"), as DBoW2 writes it");
      content = true;
      continue;
    }
    if (line.compare(0, 3, "---") == 0 || line.compare(0, 3, "...") == 0)
      fail(line_number, "a second YAML document ('" + line.substr(0, 3) + "'); a DBoW2 file holds one");
  }
  if (!content) fail(line_number, "no content after the YAML header");
}

Vocabulary ParseVocabulary(const cv::FileStorage& fs, const std::string& path) {
  const Reader r(path);
  const cv::FileNode voc = fs["vocabulary"];
  if (voc.empty() || voc.isNone()) r.Fail("", "no top-level 'vocabulary' entry (not a DBoW2 vocabulary file)");
  if (!voc.isMap()) r.Fail("", "'vocabulary' is not a map");
  const std::string top = "vocabulary";
  const int k = static_cast<int>(r.Int(voc, "k", top, 1, kMaxBranching));
  const int levels = static_cast<int>(r.Int(voc, "L", top, 1, kMaxLevels));
  const auto scoring = static_cast<ScoringType>(r.Int(voc, "scoringType", top, 0, 5));
  const auto weighting = static_cast<WeightingType>(r.Int(voc, "weightingType", top, 0, 3));

  // Nodes, in file order: record i + 1 is the i-th entry of `nodes` (record 0 is the root).
  const cv::FileNode fnodes = r.Seq(voc, "nodes", top);
  const std::size_t n = fnodes.size();  // entries actually present in the parsed file
  if (n == 0) r.Fail("vocabulary.nodes", "empty (a vocabulary needs at least one node below the root)");
  if (n >= static_cast<std::size_t>(std::numeric_limits<int>::max())) r.Fail("vocabulary.nodes", "too many nodes");
  std::vector<VocabularyNodeRecord> records(n + 1);
  std::vector<std::uint32_t> record_of_node(n + 1, 0);  // DBoW2 node id -> record; 0 = not seen
  std::vector<std::uint32_t> parent_id(n + 1, 0);       // per record, DBoW2 id of the parent
  std::vector<std::uint32_t> node_id(n + 1, 0);         // per record, its DBoW2 id
  records[0].parent = -1;
  {
    std::size_t i = 0;
    // Iterators: FileNode::operator[](int) walks the sequence from its start on every call.
    for (cv::FileNodeIterator it = fnodes.begin(); it != fnodes.end() && i < n; ++it, ++i) {
      const cv::FileNode entry = *it;
      const std::string where = "vocabulary.nodes[" + std::to_string(i) + "]";
      if (!entry.isMap()) r.Fail(where, "not a map");
      const auto id = static_cast<std::uint32_t>(r.Int(entry, "nodeId", where, 1, static_cast<long long>(n)));
      const auto pid = static_cast<std::uint32_t>(r.Int(entry, "parentId", where, 0, static_cast<long long>(n)));
      if (pid == id) r.Fail(where, "node " + std::to_string(id) + " is its own parent");
      if (record_of_node[id] != 0)
        r.Fail(where, "duplicate nodeId " + std::to_string(id) + " (also in vocabulary.nodes[" +
                          std::to_string(record_of_node[id] - 1) + "])");
      const std::size_t rec = i + 1;
      record_of_node[id] = static_cast<std::uint32_t>(rec);
      node_id[rec] = id;
      parent_id[rec] = pid;
      records[rec].weight = r.Real(entry, "weight", where);
      records[rec].descriptor = r.Descriptor(entry, where);
    }
    if (i != n) r.Fail("vocabulary.nodes", "fewer entries than its size");
  }
  // n distinct ids in 1..n: every id is present, so every parent id resolves.
  std::vector<std::uint32_t> child_count(n + 1, 0);  // per DBoW2 id
  for (std::size_t rec = 1; rec <= n; ++rec) {
    records[rec].parent = parent_id[rec] == 0 ? 0 : record_of_node[parent_id[rec]];
    ++child_count[parent_id[rec]];
  }

  // Words.
  const cv::FileNode fwords = r.Seq(voc, "words", top);
  const std::size_t w = fwords.size();
  if (w == 0) r.Fail("vocabulary.words", "empty");
  if (w > n) r.Fail("vocabulary.words", std::to_string(w) + " words but only " + std::to_string(n) + " nodes");
  {
    std::size_t i = 0;
    std::vector<std::uint8_t> word_seen(w, 0);
    for (cv::FileNodeIterator it = fwords.begin(); it != fwords.end() && i < w; ++it, ++i) {
      const cv::FileNode entry = *it;
      const std::string where = "vocabulary.words[" + std::to_string(i) + "]";
      if (!entry.isMap()) r.Fail(where, "not a map");
      const auto word = r.Int(entry, "wordId", where, 0, static_cast<long long>(w) - 1);
      const auto id = static_cast<std::uint32_t>(r.Int(entry, "nodeId", where, 1, static_cast<long long>(n)));
      if (word_seen[static_cast<std::size_t>(word)]) r.Fail(where, "duplicate wordId " + std::to_string(word));
      word_seen[static_cast<std::size_t>(word)] = 1;
      VocabularyNodeRecord& rec = records[record_of_node[id]];
      if (rec.word_id >= 0)
        r.Fail(where, "node " + std::to_string(id) + " has two words (" + std::to_string(rec.word_id) + " and " +
                          std::to_string(word) + ")");
      if (child_count[id] != 0)
        r.Fail(where, "word " + std::to_string(word) + " is on node " + std::to_string(id) + ", which is not a leaf");
      if (rec.weight < 0.0) r.Fail(where, "word " + std::to_string(word) + " has a negative weight");
      rec.word_id = word;
    }
    if (i != w) r.Fail("vocabulary.words", "fewer entries than its size");
  }
  for (std::size_t rec = 1; rec <= n; ++rec) {
    if (child_count[node_id[rec]] == 0 && records[rec].word_id < 0)
      r.Fail("vocabulary.nodes[" + std::to_string(rec - 1) + "]",
             "leaf node " + std::to_string(node_id[rec]) + " has no word");
  }

  // The tree (one root, no cycles) is checked by FromNodes; then its shape against k and L.
  Vocabulary v = Vocabulary::FromNodes(k, levels, weighting, scoring, records, path);
  for (NodeId node = 0; node < v.num_nodes(); ++node) {
    if (v.num_children(node) > k)
      r.Fail("",
             "a node has " + std::to_string(v.num_children(node)) + " children, more than k = " + std::to_string(k));
    if (v.depth(node) > levels)
      r.Fail("", "a node is at depth " + std::to_string(v.depth(node)) + ", deeper than L = " + std::to_string(levels));
  }
  return v;
}

}  // namespace

Vocabulary ReadDbow2Yaml(const std::string& path) {
  std::string data = ReadFile(path);
  if (data.empty()) throw FormatError(path + ": empty file, not a DBoW2 vocabulary");
  if (IsGzip(data)) data = Gunzip(data, path);
  if (data.empty()) throw FormatError(path + ": empty gzip content, not a DBoW2 vocabulary");
  CheckDocumentShape(data, path);
  try {
    cv::FileStorage fs;
    if (!fs.open(data, cv::FileStorage::READ | cv::FileStorage::MEMORY))
      throw FormatError(path + ": not a readable OpenCV FileStorage (YAML) file");
    std::string().swap(data);  // the parsed tree holds its own copy
    return ParseVocabulary(fs, path);
  } catch (const cv::Exception& e) {
    throw FormatError(path +
                      ": cannot parse as a DBoW2 vocabulary: " + (e.err.empty() ? std::string(e.what()) : e.err));
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    // OpenCV's YAML parser lets standard exceptions out on some malformed input (e.g.
    // std::length_error for a key that starts with ':').
    throw FormatError(path + ": cannot parse as a DBoW2 vocabulary (OpenCV FileStorage: " + e.what() + ")");
  }
}

void WriteDbow2Yaml(const Vocabulary& vocabulary, const std::string& path) {
  const Vocabulary& v = vocabulary;
  if (v.empty()) throw InvalidArgumentError("cannot save an empty vocabulary to " + path);
  if (v.num_nodes() >= static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw InvalidArgumentError(path + ": too many nodes for DBoW2's int node ids");
  std::string text;
  try {
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "vocabulary"
       << "{";
    fs << "k" << v.branching();
    fs << "L" << v.levels();
    fs << "scoringType" << static_cast<int>(v.scoring());
    fs << "weightingType" << static_cast<int>(v.weighting());
    // Breadth-first: parents before children, and each parent's children in our order.
    fs << "nodes"
       << "[";
    std::string descriptor;
    for (NodeId node = 1; node < v.num_nodes(); ++node) {
      std::uint8_t bytes[Descriptor256::kBytes];
      v.node_descriptor(node).ToBytes(bytes);
      descriptor.clear();
      for (std::uint8_t b : bytes) {
        descriptor += std::to_string(b);
        descriptor += ' ';  // FORB::toString puts a space after every value
      }
      fs << "{:";
      fs << "nodeId" << static_cast<int>(node);
      fs << "parentId" << static_cast<int>(v.parent(node));
      fs << "weight" << (v.is_leaf(node) ? v.word_weight(v.word_of_node(node)) : 0.0);
      fs << "descriptor" << descriptor;
      fs << "}";
    }
    fs << "]";
    fs << "words"
       << "[";
    for (WordId word = 0; word < v.num_words(); ++word) {
      fs << "{:";
      fs << "wordId" << static_cast<int>(word);
      fs << "nodeId" << static_cast<int>(v.node_of_word(word));
      fs << "}";
    }
    fs << "]";
    fs << "}";
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    throw IoError(path +
                  ": formatting the DBoW2 vocabulary failed: " + (e.err.empty() ? std::string(e.what()) : e.err));
  }
  const bool gzip = path.size() >= 3 && path.compare(path.size() - 3, 3, ".gz") == 0;
  WriteFileAtomically(path, gzip ? Gzip(text, path) : text);
}

}  // namespace loopdetect::internal
