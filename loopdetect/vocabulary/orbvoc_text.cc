// ORB-SLAM2 / ORB-SLAM3 ORBvoc.txt import and export.
//
// Layout (DBoW2's TemplatedVocabulary::saveToTextFile as modified by ORB-SLAM2):
//   line 1:   k L scoring weighting                 (DBoW2 enum values)
//   line n+1: parent is_leaf d0 d1 ... d31 weight   (node n = 1, 2, 3, ...; node 0 = root, implicit)
// Fields are separated by spaces or tabs. A parent always precedes its children (parent < id),
// children keep their line order (DBoW2 breaks distance ties towards the first child), and words
// are numbered by leaf line order.
//
// The importer reads the whole file in one go and parses it with a pointer-based parser, on two
// threads for large files (the real ORBvoc.txt is 145 MB, ~1.1M nodes). Every error names the file,
// the line and the field.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <string>
#include <thread>
#include <vector>

#include "loopdetect/core/file_util.h"
#include "loopdetect/core/huge_pages.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect::internal {
namespace {

constexpr int kFieldsPerLine = 2 + Descriptor256::kBytes + 1;  // parent, is_leaf, 32 bytes, weight
constexpr int kMaxBranching = 65535;                           // child counts are 16-bit
constexpr int kMaxLevels = 254;                                // depths are 8-bit
// Files larger than this are parsed on two threads.
constexpr std::size_t kParallelThreshold = std::size_t{1} << 20;

inline bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r'; }
inline bool IsDigit(char c) { return c >= '0' && c <= '9'; }

// One line's parsed fields; the leaf flag is kept apart from the record until the tree is checked.
struct ParsedNode {
  std::uint32_t parent = 0;
  bool is_leaf = false;
};

std::string FieldName(int field) {
  if (field == 0) return "parent id";
  if (field == 1) return "leaf flag";
  if (field < 2 + Descriptor256::kBytes) return "descriptor byte " + std::to_string(field - 2);
  return "weight";
}

std::string Token(const char* p, const char* end) {
  const char* q = p;
  while (q < end && !IsBlank(*q) && q - p < 24) ++q;
  std::string t(p, q);
  if (q < end && !IsBlank(*q)) t += "...";
  return "'" + t + "'";
}

// The reference parser of node line `id` in [p, end) (without its '\n'), with diagnostics: on
// failure returns false and sets *error. Used only to explain a line the fast parser rejected.
bool ParseNodeLineVerbose(const char* p, const char* end, std::uint64_t id, ParsedNode* node, Descriptor256* descriptor,
                          double* weight, std::string* error) {
  int field = 0;
  auto skip_blanks = [&] {
    while (p < end && IsBlank(*p)) ++p;
  };
  auto missing = [&]() -> bool {
    if (field == 0) {
      *error = "empty line (blank lines are only allowed at the end of the file)";
    } else {
      *error = "missing fields: found " + std::to_string(field) + " of the " + std::to_string(kFieldsPerLine) +
               " values 'parent is_leaf d0 ... d31 weight' (" + FieldName(field) + " missing)";
    }
    return false;
  };
  // Unsigned decimal integer followed by a blank or the line end; values above `max` are out of
  // range (the scan saturates, so no token length can overflow).
  auto parse_uint = [&](std::uint64_t max, std::uint64_t* value) -> bool {
    const char* start = p;
    std::uint64_t v = 0;
    for (; p < end && IsDigit(*p); ++p) v = std::min<std::uint64_t>(v * 10 + static_cast<unsigned>(*p - '0'), max + 1);
    if (p == start || (p < end && !IsBlank(*p))) {
      *error = FieldName(field) + " " + Token(start, end) + " is not a non-negative integer";
      if (field >= 2)
        *error += " in 0..255 (the file must hold 256-bit binary descriptors such as ORB: 32 byte values per node)";
      return false;
    }
    if (v > max) {
      *error = FieldName(field) + " " + Token(start, end) + " out of range 0.." + std::to_string(max);
      return false;
    }
    *value = v;
    return true;
  };

  // parent id
  skip_blanks();
  if (p == end) return missing();
  std::uint64_t parent = 0;
  if (!parse_uint(0xFFFFFFFFull, &parent)) return false;
  if (parent >= id) {
    *error = "parent id " + std::to_string(parent) + " of node " + std::to_string(id) +
             " is not smaller than the node's own id (parents must come before their children)";
    return false;
  }
  node->parent = static_cast<std::uint32_t>(parent);
  ++field;

  // leaf flag
  skip_blanks();
  if (p == end) return missing();
  std::uint64_t leaf = 0;
  if (!parse_uint(1, &leaf)) return false;
  node->is_leaf = leaf == 1;
  ++field;

  // 32 descriptor bytes
  std::uint8_t bytes[Descriptor256::kBytes];
  for (int b = 0; b < Descriptor256::kBytes; ++b, ++field) {
    skip_blanks();
    if (p == end) return missing();
    std::uint64_t v = 0;
    if (!parse_uint(255, &v)) return false;
    bytes[b] = static_cast<std::uint8_t>(v);
  }
  *descriptor = Descriptor256::FromBytes(bytes);

  // weight
  skip_blanks();
  if (p == end) return missing();
  double w = 0.0;
  const auto [ptr, ec] = std::from_chars(p, end, w);
  if (ec == std::errc::result_out_of_range) {
    *error = "weight " + Token(p, end) + " out of the range of a double";
    return false;
  }
  if (ec != std::errc() || (ptr < end && !IsBlank(*ptr))) {
    *error = "weight " + Token(p, end) + " is not a number";
    return false;
  }
  if (!std::isfinite(w)) {
    *error = "weight " + Token(p, end) + " is not finite";
    return false;
  }
  if (w < 0.0) {
    *error = "weight " + Token(p, end) + " is negative";
    return false;
  }
  *weight = w;
  p = ptr;
  ++field;

  skip_blanks();
  if (p != end) {
    *error = "trailing garbage " + Token(p, end) + " after the " + std::to_string(kFieldsPerLine) +
             " values 'parent is_leaf d0 ... d31 weight'";
    return false;
  }
  return true;
}

inline const char* SkipBlanks(const char* p, const char* end) {
  while (p < end && IsBlank(*p)) ++p;
  return p;
}

// Unsigned decimal token at p (p < end) with value <= max, followed by a blank or the line end;
// returns its end, or nullptr. Saturates, so any number of digits is safe.
inline const char* ScanUint(const char* p, const char* end, std::uint64_t max, std::uint64_t* value) {
  const char* q = p;
  std::uint64_t v = 0;
  unsigned digit;
  while (q < end && (digit = static_cast<unsigned>(static_cast<unsigned char>(*q)) - '0') <= 9) {
    v = v * 10 + digit;
    if (v > max) v = max + 1;
    ++q;
  }
  if (q == p || v > max || (q < end && !IsBlank(*q))) return nullptr;
  *value = v;
  return q;
}

// The fast parser: the same grammar as ParseNodeLineVerbose, no diagnostics, locals only.
inline bool ParseNodeLine(const char* p, const char* end, std::uint64_t id, ParsedNode* node, Descriptor256* descriptor,
                          double* weight) {
  std::uint64_t v = 0;
  p = SkipBlanks(p, end);
  if (p == end || !(p = ScanUint(p, end, 0xFFFFFFFFull, &v)) || v >= id) return false;
  node->parent = static_cast<std::uint32_t>(v);
  p = SkipBlanks(p, end);
  if (p == end || !(p = ScanUint(p, end, 1, &v))) return false;
  node->is_leaf = v == 1;
  std::uint8_t bytes[Descriptor256::kBytes];
  for (int b = 0; b < Descriptor256::kBytes; ++b) {
    p = SkipBlanks(p, end);
    if (p == end || !(p = ScanUint(p, end, 255, &v))) return false;
    bytes[b] = static_cast<std::uint8_t>(v);
  }
  *descriptor = Descriptor256::FromBytes(bytes);
  p = SkipBlanks(p, end);
  if (p == end) return false;
  double w = 0.0;
  const auto [ptr, ec] = std::from_chars(p, end, w);
  if (ec != std::errc() || (ptr < end && !IsBlank(*ptr)) || !std::isfinite(w) || w < 0.0) return false;
  *weight = w;
  return SkipBlanks(ptr, end) == end;
}

// Result of parsing a run of lines: the first failure, if any.
struct ChunkResult {
  bool ok = true;
  std::uint64_t failed_id = 0;
  std::string error;
};

void ParseLines(const char* p, const char* end, std::uint64_t* next_id, std::vector<ParsedNode>* nodes,
                std::vector<VocabularyNodeRecord>* records, ChunkResult* result) {
  std::uint64_t& id = *next_id;
  while (true) {
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    if (!eol) eol = end;
    VocabularyNodeRecord& r = (*records)[id];
    if (!ParseNodeLine(p, eol, id, &(*nodes)[id], &r.descriptor, &r.weight)) {
      ParsedNode node;
      Descriptor256 descriptor;
      double weight = 0.0;
      if (ParseNodeLineVerbose(p, eol, id, &node, &descriptor, &weight, &result->error))
        result->error = "malformed node line";  // the two parsers disagree: a bug, but still an error
      result->ok = false;
      result->failed_id = id;
      return;
    }
    ++id;
    if (eol == end) return;
    p = eol + 1;
  }
}

// Parses the lines [p, end) as nodes first_id, first_id+1, ... (runs on a worker thread: never throws).
void ParseChunk(const char* p, const char* end, std::uint64_t first_id, std::vector<ParsedNode>* nodes,
                std::vector<VocabularyNodeRecord>* records, ChunkResult* result) noexcept {
  std::uint64_t id = first_id;
  try {
    ParseLines(p, end, &id, nodes, records, result);
  } catch (const std::exception& e) {  // only std::bad_alloc while formatting a message
    result->ok = false;
    result->failed_id = id;
    result->error = e.what();
  }
}

[[noreturn]] void Fail(const std::string& path, std::uint64_t line, const std::string& what) {
  throw FormatError(path + ":" + std::to_string(line) + ": ORBvoc text: " + what);
}

}  // namespace

Vocabulary ReadOrbVocText(const std::string& path) {
  const std::string data = ReadFile(path);
  const char* p = data.data();
  const char* const file_end = data.data() + data.size();
  if (data.empty()) throw FormatError(path + ": empty file, not an ORBvoc text vocabulary");

  // Header: k L scoring weighting.
  const char* header_end = static_cast<const char*>(std::memchr(p, '\n', data.size()));
  if (!header_end) header_end = file_end;
  long long header[4] = {0, 0, 0, 0};
  static const char* const kHeaderNames[4] = {"branching factor k", "depth L", "scoring type", "weighting type"};
  const std::string expected_header = "expected the header 'k L scoring weighting' (four integers)";
  {
    const char* q = p;
    for (int i = 0; i < 4; ++i) {
      while (q < header_end && IsBlank(*q)) ++q;
      if (q == header_end) Fail(path, 1, "bad header: " + expected_header + ", " + kHeaderNames[i] + " missing");
      const auto [ptr, ec] = std::from_chars(q, header_end, header[i]);
      if (ec != std::errc() || (ptr < header_end && !IsBlank(*ptr)))
        Fail(path, 1,
             "bad header: " + expected_header + ", " + kHeaderNames[i] + " " + Token(q, header_end) +
                 " is not an integer");
      q = ptr;
    }
    while (q < header_end && IsBlank(*q)) ++q;
    if (q != header_end) Fail(path, 1, "bad header: " + expected_header + ", trailing garbage " + Token(q, header_end));
  }
  const long long k = header[0], levels = header[1], scoring = header[2], weighting = header[3];
  if (k < 1 || k > kMaxBranching)
    Fail(path, 1,
         "bad header: branching factor k = " + std::to_string(k) + " out of range 1.." + std::to_string(kMaxBranching));
  if (levels < 1 || levels > kMaxLevels)
    Fail(path, 1, "bad header: depth L = " + std::to_string(levels) + " out of range 1.." + std::to_string(kMaxLevels));
  if (scoring < 0 || scoring > 5)
    Fail(path, 1,
         "bad header: scoring type " + std::to_string(scoring) +
             " unknown (DBoW2 values: 0 = L1, 1 = L2, 2 = chi-square, 3 = KL, 4 = Bhattacharyya, 5 = dot product)");
  if (weighting < 0 || weighting > 3)
    Fail(path, 1,
         "bad header: weighting type " + std::to_string(weighting) +
             " unknown (DBoW2 values: 0 = TF-IDF, 1 = TF, 2 = IDF, 3 = binary)");

  // Node lines: everything after the header, without trailing blank lines.
  const char* body = header_end == file_end ? file_end : header_end + 1;
  const char* end = file_end;
  while (end > body && (IsBlank(end[-1]) || end[-1] == '\n')) --end;
  if (body == end) Fail(path, 2, "no node lines after the header");
  // Large files are parsed on two threads: split at the line end nearest the middle.
  const char* split = nullptr;
  if (static_cast<std::size_t>(end - body) >= kParallelThreshold && std::thread::hardware_concurrency() != 1) {
    const char* middle = body + (end - body) / 2;
    split = static_cast<const char*>(std::memchr(middle, '\n', static_cast<std::size_t>(end - middle)));
  }
  // Line counts come from the content itself (a line is at least one byte), so they are bounded
  // by the file size.
  std::uint64_t first_lines = 0, second_lines = 0;
  if (split) {
    std::thread counter([&] { second_lines = static_cast<std::uint64_t>(std::count(split + 1, end, '\n')) + 1; });
    first_lines = static_cast<std::uint64_t>(std::count(body, split, '\n')) + 1;
    counter.join();
  } else {
    first_lines = static_cast<std::uint64_t>(std::count(body, end, '\n')) + 1;
  }
  const std::uint64_t num_lines = first_lines + second_lines;
  if (num_lines >= kNoWord - 1) Fail(path, 2, "too many nodes (" + std::to_string(num_lines) + ")");
  const std::size_t n = static_cast<std::size_t>(num_lines) + 1;  // + root

  std::vector<ParsedNode> nodes;
  std::vector<VocabularyNodeRecord> records;
  ReserveHuge(&nodes, n);
  ReserveHuge(&records, n);
  nodes.resize(n);
  records.resize(n);

  ChunkResult first, second;
  if (split) {
    const std::uint64_t second_id = first_lines + 1;
    std::thread worker([&] { ParseChunk(split + 1, end, second_id, &nodes, &records, &second); });
    ParseChunk(body, split, 1, &nodes, &records, &first);
    worker.join();
  } else {
    ParseChunk(body, end, 1, &nodes, &records, &first);
  }
  // Report the first bad line of the file (line = node id + 1: the header is line 1).
  if (!first.ok) Fail(path, first.failed_id + 1, first.error);
  if (!second.ok) Fail(path, second.failed_id + 1, second.error);

  // Tree shape: leaf flags agree with the children, at most k children, at most L levels.
  std::vector<std::uint32_t> child_count(n, 0);
  std::vector<std::uint8_t> depth(n, 0);
  for (std::size_t id = 1; id < n; ++id) {
    const std::uint32_t parent = nodes[id].parent;
    if (parent != 0 && nodes[parent].is_leaf)
      Fail(path, parent + 1,
           "node " + std::to_string(parent) + " is marked as a leaf but node " + std::to_string(id) + " (line " +
               std::to_string(id + 1) + ") names it as its parent");
    if (++child_count[parent] > static_cast<std::uint64_t>(k))
      Fail(path, id + 1, "node " + std::to_string(parent) + " has more than k = " + std::to_string(k) + " children");
    const int d = depth[parent] + 1;
    if (d > levels)
      Fail(path, id + 1,
           "node " + std::to_string(id) + " at depth " + std::to_string(d) +
               ", deeper than L = " + std::to_string(levels));
    depth[id] = static_cast<std::uint8_t>(d);
  }
  std::int64_t next_word = 0;
  records[0].parent = -1;
  for (std::size_t id = 1; id < n; ++id) {
    if (!nodes[id].is_leaf && child_count[id] == 0)
      Fail(path, id + 1, "node " + std::to_string(id) + " is marked as internal (is_leaf = 0) but has no children");
    records[id].parent = nodes[id].parent;
    records[id].word_id = nodes[id].is_leaf ? next_word++ : -1;
  }
  std::vector<ParsedNode>().swap(nodes);
  return Vocabulary::FromNodes(static_cast<int>(k), static_cast<int>(levels), static_cast<WeightingType>(weighting),
                               static_cast<ScoringType>(scoring), records, path);
}

namespace {

// Decimal text of 0..255 followed by a space, for the descriptor bytes.
struct ByteText {
  char text[4];
  std::uint8_t length;
};

const ByteText* ByteTable() {
  static const auto table = [] {
    static ByteText t[256];
    for (int v = 0; v < 256; ++v) {
      char* p = t[v].text;
      p = std::to_chars(p, p + 3, v).ptr;
      *p++ = ' ';
      t[v].length = static_cast<std::uint8_t>(p - t[v].text);
    }
    return t;
  }();
  return table;
}

// The order to write the nodes in. The format has no word ids: the reader numbers words by leaf
// line order. To give back our word ids, lines must put parents before children, each node's
// children in our order (DBoW2 breaks ties towards the first) and the leaves in word order.
//  - Breadth-first (our node order) does, when words ascend in node order, as the trainer numbers
//    them: returns an empty `order` (line n = node n).
//  - Otherwise (e.g. imported from a depth-first ORBvoc.txt or a DBoW2 file), builds the order
//    greedily: for each word in turn, emit its not-yet-written ancestors and earlier siblings, then
//    the leaf. This fails only when an earlier sibling of a needed node is a leaf with a later word,
//    i.e. when no valid order exists (possible with arbitrary DBoW2 word ids); then breadth-first
//    order is used and the words come back renumbered in leaf order.
// `line_of` maps a node to its line id (node 0 = root = line id 0).
void ComputeLineOrder(const Vocabulary& v, std::vector<NodeId>* order, std::vector<NodeId>* line_of) {
  order->clear();
  line_of->clear();
  const std::size_t n = v.num_nodes();
  WordId next = 0;
  bool breadth_first = true;
  for (NodeId node = 0; node < n && breadth_first; ++node) {
    if (v.is_leaf(node)) breadth_first = v.word_of_node(node) == next++;
  }
  if (breadth_first) return;

  std::vector<std::uint8_t> written(n, 0);
  order->reserve(n);
  order->push_back(0);
  written[0] = 1;
  std::vector<NodeId> stack;
  bool feasible = true;
  for (WordId word = 0; word < v.num_words() && feasible; ++word) {
    const NodeId target = v.node_of_word(word);
    stack.assign(1, target);
    while (!stack.empty() && feasible) {
      const NodeId x = stack.back();
      if (written[x]) {
        stack.pop_back();
        continue;
      }
      const NodeId parent = v.parent(x);
      if (!written[parent]) {
        stack.push_back(parent);
        continue;
      }
      if (x != v.first_child(parent) && !written[x - 1]) {  // previous sibling
        if (v.is_leaf(x - 1)) feasible = false;             // a leaf with a later word
        stack.push_back(x - 1);
        continue;
      }
      if (v.is_leaf(x) && x != target) {
        feasible = false;
        continue;
      }
      written[x] = 1;
      order->push_back(x);
      stack.pop_back();
    }
  }
  if (!feasible || order->size() != n) {
    order->clear();
    return;
  }
  line_of->resize(n);
  for (std::size_t line = 0; line < n; ++line) (*line_of)[(*order)[line]] = static_cast<NodeId>(line);
}

// Per line at most: parent (10) + ' ' + "0 " + 32 * "255 " + weight (24, shortest round trip) + '\n'.
constexpr std::size_t kMaxLine = 11 + 2 + 32 * 4 + 24 + 1;

// Formats lines [begin, end) at `p` (room for kMaxLine per line); returns the end of the text.
char* FormatNodes(const Vocabulary& v, const std::vector<NodeId>& order, const std::vector<NodeId>& line_of,
                  std::size_t begin, std::size_t end, char* p) {
  const ByteText* bytes = ByteTable();
  const bool identity = order.empty();
  for (std::size_t line = begin; line < end; ++line) {
    const NodeId node = identity ? static_cast<NodeId>(line) : order[line];
    const NodeId parent_line = identity ? v.parent(node) : line_of[v.parent(node)];
    char* const line_end = p + kMaxLine;
    p = std::to_chars(p, line_end, parent_line).ptr;
    *p++ = ' ';
    *p++ = v.is_leaf(node) ? '1' : '0';
    *p++ = ' ';
    std::uint8_t d[Descriptor256::kBytes];
    v.node_descriptor(node).ToBytes(d);
    for (std::uint8_t b : d) {
      std::memcpy(p, bytes[b].text, 4);  // copy 4, advance by the length: branch-free
      p += bytes[b].length;
    }
    const double weight = v.is_leaf(node) ? v.word_weight(v.word_of_node(node)) : 0.0;
    p = std::to_chars(p, line_end, weight).ptr;
    *p++ = '\n';
  }
  return p;
}

}  // namespace

void WriteOrbVocText(const Vocabulary& vocabulary, const std::string& path) {
  const Vocabulary& v = vocabulary;
  if (v.empty()) throw InvalidArgumentError("cannot save an empty vocabulary to " + path);
  std::vector<NodeId> order, line_of;
  ComputeLineOrder(v, &order, &line_of);
  std::string out = std::to_string(v.branching()) + " " + std::to_string(v.levels()) + " " +
                    std::to_string(static_cast<int>(v.scoring())) + " " +
                    std::to_string(static_cast<int>(v.weighting())) + "\n";
  const std::size_t n = v.num_nodes();
  // One buffer with room for the longest lines; two threads format the two halves in place, then
  // the second half moves down to close the gap.
  const std::size_t header = out.size();
  ReserveHuge(&out, header + (n - 1) * kMaxLine);
  out.resize(header + (n - 1) * kMaxLine);
  char* const base = out.data() + header;
  char* text_end = nullptr;
  if (n > 65536 && std::thread::hardware_concurrency() != 1) {
    const std::size_t middle = n / 2;
    char* const second = base + (middle - 1) * kMaxLine;
    char* second_end = nullptr;
    std::thread worker([&] { second_end = FormatNodes(v, order, line_of, middle, n, second); });
    char* const first_end = FormatNodes(v, order, line_of, 1, middle, base);
    worker.join();
    std::memmove(first_end, second, static_cast<std::size_t>(second_end - second));
    text_end = first_end + (second_end - second);
  } else {
    text_end = FormatNodes(v, order, line_of, 1, n, base);
  }
  out.resize(static_cast<std::size_t>(text_end - out.data()));
  WriteFileAtomically(path, out);
}

}  // namespace loopdetect::internal
