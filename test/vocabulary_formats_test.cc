// Vocabulary file formats: ORB-SLAM's ORBvoc.txt, DBoW2's .yml / .yml.gz and our binary .ldv.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "loopdetect/core/checksum.h"
#include "loopdetect/core/random.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect {
namespace {

namespace fs = std::filesystem;

// --- helpers ------------------------------------------------------------------------------

void WriteBytes(const std::string& path, const std::string& content) {
  // Unlink first: truncating a file with unwritten data makes ext4 flush it (auto_da_alloc).
  std::remove(path.c_str());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs `f`, expects it to throw E, returns the message ("" and a failure when it does not).
template <typename E, typename F>
std::string MessageOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw the wrong exception type: " << e.what();
    return "";
  }
  ADD_FAILURE() << "did not throw";
  return "";
}

void ExpectContainsAll(const std::string& message, std::initializer_list<std::string> parts) {
  for (const std::string& part : parts)
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
}

std::vector<Descriptor256> RandomDescriptors(std::size_t count, std::uint64_t seed) {
  internal::Random rng(seed);
  std::vector<Descriptor256> out(count);
  for (Descriptor256& d : out)
    for (auto& w : d.words) w = rng.Next();
  return out;
}

Vocabulary TrainSmall(int k, int levels, WeightingType weighting, ScoringType scoring, std::uint64_t seed) {
  std::vector<std::vector<Descriptor256>> images;
  for (int i = 0; i < 30; ++i) images.push_back(RandomDescriptors(40, seed * 1000 + static_cast<std::uint64_t>(i)));
  VocabularyTrainOptions options;
  options.branching = k;
  options.levels = levels;
  options.weighting = weighting;
  options.scoring = scoring;
  options.seed = seed;
  options.num_threads = 1;
  return Vocabulary::Train(images, options);
}

// 32 equal bytes, as the text formats write a descriptor.
std::string Bytes(int value) {
  std::string s;
  for (int i = 0; i < 32; ++i) s += (i ? " " : "") + std::to_string(value);
  return s;
}

Descriptor256 Uniform(std::uint8_t value) {
  std::uint8_t bytes[32];
  std::memset(bytes, value, sizeof(bytes));
  return Descriptor256::FromBytes(bytes);
}

// A gzip file holding `data` in one stored (uncompressed) deflate block: lets the tests write
// .gz files by hand without linking zlib.
std::string GzipStored(const std::string& data) {
  std::uint32_t table[256];
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int b = 0; b < 8; ++b) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  std::uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char c : data) crc = table[(crc ^ c) & 0xFF] ^ (crc >> 8);
  crc ^= 0xFFFFFFFFu;
  auto le16 = [](std::uint32_t v) {
    return std::string{static_cast<char>(v & 0xFF), static_cast<char>((v >> 8) & 0xFF)};
  };
  auto le32 = [&](std::uint32_t v) { return le16(v & 0xFFFF) + le16(v >> 16); };
  std::string out("\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03", 10);
  std::size_t pos = 0;
  do {  // stored blocks of at most 65535 bytes
    const std::size_t len = std::min<std::size_t>(data.size() - pos, 65535);
    const bool last = pos + len == data.size();
    out += static_cast<char>(last ? 1 : 0);
    out += le16(static_cast<std::uint32_t>(len)) + le16(static_cast<std::uint32_t>(~len & 0xFFFF));
    out.append(data, pos, len);
    pos += len;
  } while (pos < data.size());
  return out + le32(crc) + le32(static_cast<std::uint32_t>(data.size()));
}

class FormatsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "_" + info->name();
    for (char& c : name)
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    dir_ = fs::temp_directory_path() / ("loopdetect_formats_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& content) const {
    const std::string path = Path(name);
    WriteBytes(path, content);
    return path;
  }

  fs::path dir_;
};

// --- hand-written files ---------------------------------------------------------------------
//
// Both describe this tree (k = 3, L = 2), in DBoW2's depth-first id order, not breadth-first:
//
//   file id:      1 (00)        2 (0F, leaf)      3 (FF)
//                 /  |  |                         /    |
//   file id:  6(01) 7(02) 8(04)              4(F0)    5(FC)        (every byte of a descriptor = the hex value)
//
// Breadth-first, our node ids are: 1,2,3 -> 1,2,3; 6,7,8 -> 4,5,6; 4,5 -> 7,8.

std::string OrbVocText(const std::string& header = "3 2 1 2") {
  return header + "\n" + "0 0 " + Bytes(0x00) + " 0\n" + "0 1 " + Bytes(0x0F) + " 1.5\n" + "0 0 " + Bytes(0xFF) +
         " 0\n" + "3 1 " + Bytes(0xF0) + " 0.25\n" + "3 1 " + Bytes(0xFC) + " 2.0625\n" + "1 1 " + Bytes(0x01) +
         " 3\n" + "1 1 " + Bytes(0x02) + " 0.1\n" + "1 1 " + Bytes(0x04) + " 1e-3\n";
}

// The ORBvoc text with line `line` (1-based, header = 1) replaced.
std::string OrbVocTextWithLine(int line, const std::string& replacement) {
  std::istringstream in(OrbVocText());
  std::string out, l;
  for (int i = 1; std::getline(in, l); ++i) out += (i == line ? replacement : l) + "\n";
  return out;
}

// One DBoW2 node entry (flow map, as OpenCV writes them).
std::string YamlNode(int id, int parent, const std::string& weight, const std::string& descriptor) {
  return "      - { nodeId:" + std::to_string(id) + ", parentId:" + std::to_string(parent) + ", weight:" + weight +
         ", descriptor:\"" + descriptor + " \" }\n";
}

std::string YamlWord(int word, int node) {
  return "      - { wordId:" + std::to_string(word) + ", nodeId:" + std::to_string(node) + " }\n";
}

// Same tree; nodes listed in DBoW2's save order; word ids deliberately not in leaf order.
std::string Dbow2Yaml(const std::string& head = "   k: 3\n   L: 2\n   scoringType: 0\n   weightingType: 0\n",
                      std::string nodes = "", std::string words = "") {
  if (nodes.empty()) {
    nodes = YamlNode(1, 0, "0.", Bytes(0x00)) + YamlNode(2, 0, "1.5", Bytes(0x0F)) + YamlNode(3, 0, "0.", Bytes(0xFF)) +
            YamlNode(7, 3, "0.25", Bytes(0xF0)) + YamlNode(8, 3, "2.0625", Bytes(0xFC)) +
            YamlNode(4, 1, "3.", Bytes(0x01)) + YamlNode(5, 1, "0.1", Bytes(0x02)) +
            YamlNode(6, 1, "1e-3", Bytes(0x04));
  }
  if (words.empty()) {
    words = YamlWord(0, 6) + YamlWord(1, 2) + YamlWord(2, 8) + YamlWord(3, 4) + YamlWord(4, 7) + YamlWord(5, 5);
  }
  return "%YAML:1.0\n---\nvocabulary:\n" + head + "   nodes:\n" + nodes + "   words:\n" + words;
}

// The breadth-first shape both hand-written files must give.
void ExpectHandWrittenTree(const Vocabulary& v) {
  EXPECT_EQ(v.branching(), 3);
  EXPECT_EQ(v.levels(), 2);
  ASSERT_EQ(v.num_nodes(), 9u);
  ASSERT_EQ(v.num_words(), 6u);
  EXPECT_EQ(v.first_child(0), 1u);
  EXPECT_EQ(v.num_children(0), 3);
  EXPECT_EQ(v.first_child(1), 4u);
  EXPECT_EQ(v.num_children(1), 3);
  EXPECT_TRUE(v.is_leaf(2));
  EXPECT_EQ(v.first_child(3), 7u);
  EXPECT_EQ(v.num_children(3), 2);
  const NodeId parents[9] = {0, 0, 0, 0, 1, 1, 1, 3, 3};
  const std::uint8_t bytes[9] = {0x00, 0x00, 0x0F, 0xFF, 0x01, 0x02, 0x04, 0xF0, 0xFC};
  const int depths[9] = {0, 1, 1, 1, 2, 2, 2, 2, 2};
  for (NodeId n = 1; n < 9; ++n) {
    EXPECT_EQ(v.parent(n), parents[n]) << "node " << n;
    EXPECT_EQ(v.node_descriptor(n), Uniform(bytes[n])) << "node " << n;
    EXPECT_EQ(v.depth(n), depths[n]) << "node " << n;
  }
  for (NodeId n : {0u, 1u, 3u}) EXPECT_EQ(v.word_of_node(n), kNoWord) << "node " << n;
}

// --- ORBvoc text import -----------------------------------------------------------------------

using OrbVocImport = FormatsTest;

TEST_F(OrbVocImport, AHandWrittenFileGivesTheExpectedTreeWordsAndWeights) {
  const Vocabulary v = Vocabulary::Load(Write("ORBvoc.txt", OrbVocText()));
  ExpectHandWrittenTree(v);
  EXPECT_EQ(v.scoring(), ScoringType::kL2);
  EXPECT_EQ(v.weighting(), WeightingType::kIdf);
  // Words are numbered in line order of the leaves: lines 2,4,5,6,7,8 -> our nodes 2,7,8,4,5,6.
  const NodeId word_nodes[6] = {2, 7, 8, 4, 5, 6};
  const double weights[6] = {1.5, 0.25, 2.0625, 3.0, 0.1, 1e-3};
  for (WordId w = 0; w < 6; ++w) {
    EXPECT_EQ(v.node_of_word(w), word_nodes[w]) << "word " << w;
    EXPECT_EQ(v.word_of_node(word_nodes[w]), w) << "word " << w;
    EXPECT_EQ(v.word_weight(w), weights[w]) << "word " << w;  // exact: the parser rounds correctly
  }
}

TEST_F(OrbVocImport, AChosenDescriptorWalksToTheExpectedWordAndDirectIndexNode) {
  const Vocabulary v = Vocabulary::Load(Write("ORBvoc.txt", OrbVocText()));
  // FE: nearest of 00/0F/FF is FF (1 bit per byte), then FC (1 bit) over F0 (3 bits).
  NodeId node = 0;
  EXPECT_EQ(v.TransformOne(Uniform(0xFE), 1, &node), 2u);
  EXPECT_EQ(node, 3u);  // one level up from the leaves = depth 1
  // 00: ties between 01, 02 and 04 go to the first child in file order (DBoW2's rule): word 3.
  EXPECT_EQ(v.TransformOne(Uniform(0x00)), 3u);
  // 0F ends at a leaf at depth 1: the direct-index node is the word's node itself.
  EXPECT_EQ(v.TransformOne(Uniform(0x0F), 0, &node), 0u);
  EXPECT_EQ(node, 2u);
  // IDF + L2: each word once, weighted by its IDF, L2-normalised.
  const BowVector bow = v.Transform({Uniform(0xFE), Uniform(0x00), Uniform(0xFE)});
  ASSERT_EQ(bow.size(), 2u);
  const double norm = std::sqrt(2.0625 * 2.0625 + 3.0 * 3.0);
  EXPECT_EQ(bow.entries[0].word, 2u);
  EXPECT_DOUBLE_EQ(bow.entries[0].weight, 2.0625 / norm);
  EXPECT_EQ(bow.entries[1].word, 3u);
  EXPECT_DOUBLE_EQ(bow.entries[1].weight, 3.0 / norm);
}

TEST_F(OrbVocImport, CrlfLineEndsTabsExtraSpacesAndTrailingBlankLinesAreAccepted) {
  std::string text = OrbVocText("3  2\t1 2");  // ORB-SLAM writes "k L  scoring weighting"
  std::string crlf;
  for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const Vocabulary expected = Vocabulary::Load(Write("a.txt", OrbVocText()));
  EXPECT_EQ(Vocabulary::Load(Write("crlf.txt", crlf + "\r\n\n  \n")), expected);
  // No newline at the end of the file, two spaces before the weight (ORB-SLAM's own output).
  std::string spaced = OrbVocTextWithLine(9, "1 1 " + Bytes(0x04) + "  1e-3");
  spaced.pop_back();
  EXPECT_EQ(Vocabulary::Load(Write("spaced.txt", spaced)), expected);
}

TEST_F(OrbVocImport, ALargeFileSplitAcrossTwoThreadsRoundTripsAndReportsTheRightLine) {
  // 111,111 nodes, ~15 MB: both the exporter and the importer take their two-thread paths.
  const Vocabulary v = internal::MakeSyntheticVocabulary(10, 5, 3);
  const std::string path = Path("large.txt");
  v.Save(path);
  EXPECT_EQ(Vocabulary::Load(path), v);
  const std::string text = ReadBytes(path);
  auto line_start = [&](int line) {  // 1-based
    std::size_t pos = 0;
    for (int l = 1; l < line; ++l) pos = text.find('\n', pos) + 1;
    return pos;
  };
  auto with_bad_lines = [&](std::initializer_list<int> lines) {
    std::string bad = text;
    for (int line : lines) bad.replace(line_start(line), 1, "x");  // the parent id becomes 'x...'
    return Write("bad.txt", bad);
  };
  const std::string late = with_bad_lines({100001});  // in the second half
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(late); }), {late + ":100001:", "parent id 'x"});
  const std::string both = with_bad_lines({10, 100001});  // the first bad line of the file wins
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(both); }), {both + ":10:"});
}

// --- ORBvoc text errors ------------------------------------------------------------------------

using OrbVocErrors = FormatsTest;

TEST_F(OrbVocErrors, AMissingFileIsAnIoErrorNamingTheFile) {
  const std::string path = Path("missing.txt");
  ExpectContainsAll(MessageOf<IoError>([&] { Vocabulary::Load(path); }), {path});
  ExpectContainsAll(MessageOf<IoError>([&] { internal::ReadOrbVocText(path); }), {path});
}

TEST_F(OrbVocErrors, AnEmptyFileIsAFormatErrorNamingTheFile) {
  const std::string path = Write("empty.txt", "");
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path, "empty"});
  ExpectContainsAll(MessageOf<FormatError>([&] { internal::ReadOrbVocText(path); }), {path, "empty"});
}

TEST_F(OrbVocErrors, AHeaderWithoutNodesNamesLineTwo) {
  const std::string path = Write("header.txt", "10 6 0 0\n\n");
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path + ":2:", "no node lines"});
}

TEST_F(OrbVocErrors, ABadHeaderNamesLineOneAndTheField) {
  struct Case {
    std::string header, expected;
  };
  const Case cases[] = {
      {"3 2 1", "weighting type missing"},
      {"3 x 1 2", "depth L 'x' is not an integer"},
      {"3 2 1 2 7", "trailing garbage '7'"},
      {"0 2 1 2", "k = 0 out of range"},
      {"3 0 1 2", "L = 0 out of range"},
      {"3 2 6 2", "scoring type 6 unknown"},
      {"3 2 1 4", "weighting type 4 unknown"},
      {"3 2 -1 2", "scoring type -1 unknown"},
      {"3 99999999999999999999 1 2", "depth L '99999999999999999999' is not an integer"},
  };
  for (const Case& c : cases) {
    const std::string path = Write("header.txt", OrbVocText(c.header));
    ExpectContainsAll(MessageOf<FormatError>([&] { internal::ReadOrbVocText(path); }), {path + ":1:", c.expected});
  }
}

TEST_F(OrbVocErrors, EveryMalformedNodeLineIsReportedWithItsLineNumberAndWhatIsWrong) {
  const std::string good = "3 1 " + Bytes(0xF0) + " 0.25";  // line 5
  std::string bytes_256 = "3 1 " + Bytes(0xF0) + " 0.25";
  bytes_256.replace(4 + 4 * 5, 3, "256");  // descriptor byte 5
  struct Case {
    int line;
    std::string text, expected;
  };
  const Case cases[] = {
      {5, bytes_256, "descriptor byte 5 '256' out of range 0..255"},
      {5, "3 1 " + Bytes(0xF0).substr(0, 40), "missing fields: found 12 of the 35 values"},
      {5, good + " 7", "trailing garbage '7'"},
      {5, good + "x", "weight '0.25x' is not a number"},
      {5, "3 1 " + Bytes(0xF0) + " nan", "weight 'nan' is not finite"},
      {5, "3 1 " + Bytes(0xF0) + " inf", "weight 'inf' is not finite"},
      {5, "3 1 " + Bytes(0xF0) + " -1", "weight '-1' is negative"},
      {5, "3 1 " + Bytes(0xF0) + " 1e999", "out of the range of a double"},
      {5, "3 1 " + Bytes(0xF0) + " abc", "weight 'abc' is not a number"},
      {5, "4 1 " + Bytes(0xF0) + " 0.25", "parent id 4 of node 4 is not smaller than the node's own id"},
      {5, "99999999999 1 " + Bytes(0xF0) + " 0.25", "parent id '99999999999' out of range"},
      {5, "-3 1 " + Bytes(0xF0) + " 0.25", "parent id '-3' is not a non-negative integer"},
      {5, "3 2 " + Bytes(0xF0) + " 0.25", "leaf flag '2' out of range 0..1"},
      {5, "", "empty line"},
      {5, "   \t", "empty line"},
      {5, "3 1 0.5 " + Bytes(0xF0).substr(2) + " 0.25",
       "descriptor byte 0 '0.5' is not a non-negative integer in 0..255"},
      {5, "3 1 " + Bytes(0xF0) + " " + Bytes(0xF0) + " 0.25", "trailing garbage"},
      // Tree shape (the line of the offending node).
      {3, "0 0 " + Bytes(0x0F) + " 1.5", "node 2 is marked as internal (is_leaf = 0) but has no children"},
      {5, "2 1 " + Bytes(0xF0) + " 0.25", "node 2 is marked as a leaf but node 4 (line 5) names it as its parent"},
  };
  for (const Case& c : cases) {
    const std::string path = Write("bad.txt", OrbVocTextWithLine(c.line, c.text));
    const int reported = c.expected.find("marked as a leaf") != std::string::npos ? 3 : c.line;
    ExpectContainsAll(MessageOf<FormatError>([&] { internal::ReadOrbVocText(path); }),
                      {path + ":" + std::to_string(reported) + ":", c.expected});
  }
}

TEST_F(OrbVocErrors, ABlankLineBetweenNodesIsAnError) {
  std::string text = OrbVocText();
  text.insert(text.find('\n', text.find('\n') + 1) + 1, "\n");  // after line 2
  const std::string path = Write("blank.txt", text);
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path + ":3:", "empty line"});
}

TEST_F(OrbVocErrors, ATreeWiderThanKOrDeeperThanLIsAnError) {
  const std::string wide = Write("wide.txt", OrbVocText("2 2 1 2"));
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(wide); }),
                    {wide + ":4:", "more than k = 2 children"});
  const std::string deep = Write("deep.txt", OrbVocText("3 1 1 2"));
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(deep); }), {deep + ":5:", "deeper than L = 1"});
}

TEST_F(OrbVocErrors, ATruncatedFileNamesItsLastLine) {
  std::string text = OrbVocText();
  text.resize(text.size() - 60);
  const std::string path = Write("truncated.txt", text);
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path + ":9:", "missing fields"});
}

TEST_F(OrbVocErrors, NoTruncationOrCorruptedByteCrashesOrThrowsAnythingButFormatError) {
  const std::string text = OrbVocText();
  const std::string path = Path("fuzz.txt");
  int loaded = 0;
  auto attempt = [&](const std::string& content) {
    WriteBytes(path, content);
    try {
      internal::ReadOrbVocText(path);
      ++loaded;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      // The fast parser and the diagnosing parser must agree on what is malformed.
      EXPECT_EQ(std::string(e.what()).find("malformed node line"), std::string::npos) << e.what();
    }
  };
  for (std::size_t size = 0; size < text.size(); ++size) attempt(text.substr(0, size));
  for (std::size_t i = 0; i < text.size(); ++i) {
    for (char c : {'x', ' ', '\n', '9', '-', '.', '\0'}) {
      std::string corrupt = text;
      corrupt[i] = c;
      attempt(corrupt);
    }
  }
  EXPECT_GT(loaded, 0);  // some corruptions are harmless (a digit in a weight, a space for a newline at the end)
}

// --- ORBvoc text export -------------------------------------------------------------------------

using OrbVocExport = FormatsTest;

TEST_F(OrbVocExport, ATrainedVocabularyIsWrittenBreadthFirstOneLinePerNode) {
  const Vocabulary v = TrainSmall(3, 2, WeightingType::kTf, ScoringType::kChiSquare, 8);
  const std::string out = Path("out.txt");
  v.Save(out);
  std::istringstream lines(ReadBytes(out));
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "3 2 2 1");  // k L scoring weighting
  std::size_t count = 1;
  for (NodeId node = 1; std::getline(lines, line); ++node, ++count) {
    if (node >= v.num_nodes()) continue;
    std::string expected = std::to_string(v.parent(node)) + (v.is_leaf(node) ? " 1 " : " 0 ");
    for (int b = 0; b < 32; ++b) expected += std::to_string(v.node_descriptor(node).Byte(b)) + " ";
    expected += v.is_leaf(node) ? "1" : "0";  // TF weights are 1; internal nodes 0
    EXPECT_EQ(line, expected) << "line " << count + 1;
  }
  EXPECT_EQ(count, v.num_nodes());  // header + one line per node but the root
  EXPECT_EQ(Vocabulary::Load(out), v);
}

TEST_F(OrbVocExport, AnImportedDepthFirstFileIsWrittenBackInItsOwnOrderKeepingTheWordIds) {
  // The words of the hand-written file are numbered depth-first (as in ORB-SLAM's ORBvoc.txt),
  // not in our breadth-first leaf order: plain breadth-first lines would renumber them.
  const Vocabulary v = Vocabulary::Load(Write("in.txt", OrbVocText()));
  const std::string out = Path("out.txt");
  v.Save(out);
  std::string expected = OrbVocText();
  expected.replace(expected.find("1e-3"), 4, "0.001");
  EXPECT_EQ(ReadBytes(out), expected);
  EXPECT_EQ(Vocabulary::Load(out), v);
  EXPECT_FALSE(fs::exists(out + ".tmp." + std::to_string(::getpid())));
}

TEST_F(OrbVocExport, ADbow2FileWithWordIdsInDepthFirstLeafOrderKeepsThem) {
  // DBoW2 numbers words in node id order, which is depth-first: representable as text.
  const std::string words =
      YamlWord(0, 2) + YamlWord(1, 7) + YamlWord(2, 8) + YamlWord(3, 4) + YamlWord(4, 5) + YamlWord(5, 6);
  const Vocabulary v = Vocabulary::Load(
      Write("in.yml", Dbow2Yaml("   k: 3\n   L: 2\n   scoringType: 0\n   weightingType: 0\n", "", words)));
  v.Save(Path("out.txt"));
  EXPECT_EQ(Vocabulary::Load(Path("out.txt")), v);
}

TEST_F(OrbVocExport, WordsAreRenumberedInLeafOrderWhenTheSourceNumberedThemOtherwise) {
  // The text format has no word ids: a vocabulary whose words are not in leaf order (here from
  // DBoW2) comes back with the same tree and weights per node, words numbered by leaf order.
  const Vocabulary from_yaml = Vocabulary::Load(Write("in.yml", Dbow2Yaml()));
  const std::string out = Path("out.txt");
  from_yaml.Save(out);
  const Vocabulary back = Vocabulary::Load(out);
  ASSERT_EQ(back.num_nodes(), from_yaml.num_nodes());
  WordId next = 0;
  for (NodeId n = 0; n < back.num_nodes(); ++n) {
    EXPECT_EQ(back.parent(n), from_yaml.parent(n));
    EXPECT_EQ(back.node_descriptor(n), from_yaml.node_descriptor(n));
    if (!back.is_leaf(n)) continue;
    EXPECT_EQ(back.word_of_node(n), next++);
    EXPECT_EQ(back.word_weight(back.word_of_node(n)), from_yaml.word_weight(from_yaml.word_of_node(n)));
  }
}

// --- DBoW2 YAML import --------------------------------------------------------------------------

using Dbow2Import = FormatsTest;

void ExpectHandWrittenYamlVocabulary(const Vocabulary& v) {
  ExpectHandWrittenTree(v);
  EXPECT_EQ(v.scoring(), ScoringType::kL1);
  EXPECT_EQ(v.weighting(), WeightingType::kTfIdf);
  // wordId -> file node id 6,2,8,4,7,5 -> our nodes 6,2,8,4,7,5 (file ids 4..8 map to 7,8,4,5,6).
  const NodeId word_nodes[6] = {6, 2, 8, 4, 7, 5};
  const double weights[6] = {1e-3, 1.5, 2.0625, 3.0, 0.25, 0.1};
  for (WordId w = 0; w < 6; ++w) {
    EXPECT_EQ(v.node_of_word(w), word_nodes[w]) << "word " << w;
    EXPECT_EQ(v.word_of_node(word_nodes[w]), w) << "word " << w;
    EXPECT_EQ(v.word_weight(w), weights[w]) << "word " << w;
  }
}

TEST_F(Dbow2Import, AHandWrittenYmlGivesTheExpectedTreeWordsAndWeights) {
  ExpectHandWrittenYamlVocabulary(Vocabulary::Load(Write("voc.yml", Dbow2Yaml())));
}

TEST_F(Dbow2Import, AHandWrittenYmlGzGivesTheSameVocabulary) {
  const Vocabulary plain = Vocabulary::Load(Write("voc.yml", Dbow2Yaml()));
  const Vocabulary gz = Vocabulary::Load(Write("voc.yml.gz", GzipStored(Dbow2Yaml())));
  ExpectHandWrittenYamlVocabulary(gz);
  EXPECT_EQ(gz, plain);
  // Detected by content: a gzip file with another name loads too.
  EXPECT_EQ(Vocabulary::Load(Write("voc.bin", GzipStored(Dbow2Yaml()))), plain);
}

TEST_F(Dbow2Import, AChosenDescriptorWalksToTheExpectedWord) {
  const Vocabulary v = Vocabulary::Load(Write("voc.yml", Dbow2Yaml()));
  NodeId node = 0;
  EXPECT_EQ(v.TransformOne(Uniform(0xFE), 1, &node), 2u);  // our node 8
  EXPECT_EQ(node, 3u);
  EXPECT_EQ(v.TransformOne(Uniform(0x00)), 3u);  // tie -> first child in file order: file id 4
  const BowVector bow = v.Transform({Uniform(0xFE), Uniform(0x00), Uniform(0xFE)});
  ASSERT_EQ(bow.size(), 2u);
  // TF-IDF + L1: weights accumulate per occurrence (2 x 2.0625 and 3), then L1-normalised.
  EXPECT_EQ(bow.entries[0].word, 2u);
  EXPECT_DOUBLE_EQ(bow.entries[0].weight, 4.125 / 7.125);
  EXPECT_EQ(bow.entries[1].word, 3u);
  EXPECT_DOUBLE_EQ(bow.entries[1].weight, 3.0 / 7.125);
}

TEST_F(Dbow2Import, BlockStyleMapsAndIntegerWeightsAreAccepted) {
  std::string nodes;
  const int parents[8] = {0, 0, 0, 3, 3, 1, 1, 1};
  const int ids[8] = {1, 2, 3, 7, 8, 4, 5, 6};
  const char* weights[8] = {"0", "1.5", "0", "0.25", "2.0625", "3", "0.1", "1.0000000000000000e-03"};
  const int bytes[8] = {0x00, 0x0F, 0xFF, 0xF0, 0xFC, 0x01, 0x02, 0x04};
  for (int i = 0; i < 8; ++i) {
    nodes += "      -\n         nodeId: " + std::to_string(ids[i]) +
             "\n         parentId: " + std::to_string(parents[i]) + "\n         weight: " + weights[i] +
             "\n         descriptor: \"" + Bytes(bytes[i]) + "\"\n";
  }
  EXPECT_EQ(Vocabulary::Load(
                Write("block.yml", Dbow2Yaml("   k: 3\n   L: 2\n   scoringType: 0\n   weightingType: 0\n", nodes))),
            Vocabulary::Load(Write("flow.yml", Dbow2Yaml())));
}

// --- DBoW2 YAML errors --------------------------------------------------------------------------

using Dbow2Errors = FormatsTest;

TEST_F(Dbow2Errors, AMissingFileIsAnIoErrorNamingTheFile) {
  const std::string path = Path("missing.yml");
  ExpectContainsAll(MessageOf<IoError>([&] { Vocabulary::Load(path); }), {path});
  ExpectContainsAll(MessageOf<IoError>([&] { internal::ReadDbow2Yaml(path); }), {path});
}

TEST_F(Dbow2Errors, AnEmptyFileIsAFormatErrorNamingTheFile) {
  const std::string path = Write("empty.yml", "");
  ExpectContainsAll(MessageOf<FormatError>([&] { internal::ReadDbow2Yaml(path); }), {path, "empty"});
  const std::string gz = Write("empty.yml.gz", GzipStored(""));
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(gz); }), {gz, "empty"});
}

TEST_F(Dbow2Errors, TextThatOpenCvCannotParseIsAFormatErrorNamingTheFile) {
  std::string text = Dbow2Yaml();
  text.resize(text.size() / 2);  // cut inside a flow map
  for (const std::string& content : {text, std::string("%YAML:1.0\n---\nvocabulary: { k: [ 3\n"),
                                     std::string("%YAML:1.0\n\x01\x02\xff garbage: : :\n  - ]\n")}) {
    const std::string path = Write("bad.yml", content);
    ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path});
  }
}

TEST_F(Dbow2Errors, AFileWithoutAVocabularyIsAFormatError) {
  const std::string path = Write("other.yml", "%YAML:1.0\n---\ncamera_matrix: 3\n");
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path, "no top-level 'vocabulary'"});
}

TEST_F(Dbow2Errors, EveryInvalidEntryIsReportedWithTheFileAndWhereItIs) {
  const std::string head = "   k: 3\n   L: 2\n   scoringType: 0\n   weightingType: 0\n";
  const std::string n1 = YamlNode(1, 0, "0.", Bytes(0x00)), n2 = YamlNode(2, 0, "1.5", Bytes(0x0F)),
                    n3 = YamlNode(3, 0, "0.", Bytes(0xFF)), n7 = YamlNode(7, 3, "0.25", Bytes(0xF0)),
                    n8 = YamlNode(8, 3, "2.0625", Bytes(0xFC)), n4 = YamlNode(4, 1, "3.", Bytes(0x01)),
                    n5 = YamlNode(5, 1, "0.1", Bytes(0x02)), n6 = YamlNode(6, 1, "1e-3", Bytes(0x04));
  const std::string rest = n8 + n4 + n5 + n6;  // entries 4..7
  const std::string words =
      YamlWord(0, 6) + YamlWord(1, 2) + YamlWord(2, 8) + YamlWord(3, 4) + YamlWord(4, 7) + YamlWord(5, 5);
  std::string with_256 = Bytes(0x00);
  with_256.replace(0, 1, "256");
  struct Case {
    std::string text, expected;
  };
  const Case cases[] = {
      {Dbow2Yaml("   L: 2\n   scoringType: 0\n   weightingType: 0\n"), "vocabulary: missing key 'k'"},
      {Dbow2Yaml("   k: 3\n   L: two\n   scoringType: 0\n   weightingType: 0\n"), "'L' is not an integer"},
      {Dbow2Yaml("   k: 3\n   L: 2\n   scoringType: 9\n   weightingType: 0\n"), "'scoringType' = 9 out of range 0..5"},
      {Dbow2Yaml("   k: 3\n   L: 2\n   scoringType: 0\n   weightingType: -1\n"),
       "'weightingType' = -1 out of range 0..3"},
      {"%YAML:1.0\n---\nvocabulary:\n" + head + "   words:\n" + words, "missing key 'nodes'"},
      {"%YAML:1.0\n---\nvocabulary:\n" + head + "   nodes: 3\n   words:\n" + words, "'nodes' is not a sequence"},
      {"%YAML:1.0\n---\nvocabulary:\n" + head + "   nodes:\n" + n1 + n2 + n3 + n7 + rest, "missing key 'words'"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(9, 3, "0.25", Bytes(0xF0)) + rest, words),
       "vocabulary.nodes[3]: 'nodeId' = 9 out of range 1..8"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(3, 3, "0.25", Bytes(0xF0)) + rest, words), "node 3 is its own parent"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(2, 3, "0.25", Bytes(0xF0)) + rest, words),
       "vocabulary.nodes[3]: duplicate nodeId 2 (also in vocabulary.nodes[1])"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(7, 12, "0.25", Bytes(0xF0)) + rest, words),
       "'parentId' = 12 out of range 0..8"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(7, 3, "x", Bytes(0xF0)) + rest, words), "'weight' is not a number"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(7, 3, "-0.25", Bytes(0xF0)) + rest, words),
       "word 4 has a negative weight"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(7, 3, ".nan", Bytes(0xF0)) + rest, words), "vocabulary.nodes[3]"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(7, 3, "0.25", Bytes(0xF0).substr(4)) + rest, words),
       "descriptor has 31 byte values, expected 32"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(7, 3, "0.25", Bytes(0xF0) + " 1") + rest, words),
       "descriptor has more than 32 byte values"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(7, 3, "0.25", with_256) + rest, words),
       "descriptor value 256 out of range 0..255"},
      {Dbow2Yaml(head, n1 + n2 + n3 + YamlNode(7, 3, "0.25", "0.5 " + Bytes(0).substr(2)) + rest, words),
       "descriptor value '0.5"},
      {Dbow2Yaml(head, n1 + n2 + n3 + "      - { nodeId:7, parentId:3, weight:0.25, descriptor:7 }\n" + rest, words),
       "'descriptor' is not a string of 32 byte values"},
      {Dbow2Yaml(head, n1 + n2 + n3 + "      - { nodeId:7, parentId:3, weight:0.25 }\n" + rest, words),
       "vocabulary.nodes[3]: missing key 'descriptor'"},
      {Dbow2Yaml(head, "",
                 YamlWord(0, 6) + YamlWord(0, 2) + YamlWord(2, 8) + YamlWord(3, 4) + YamlWord(4, 7) + YamlWord(5, 5)),
       "vocabulary.words[1]: duplicate wordId 0"},
      {Dbow2Yaml(head, "",
                 YamlWord(0, 6) + YamlWord(1, 2) + YamlWord(2, 8) + YamlWord(3, 4) + YamlWord(4, 7) + YamlWord(6, 5)),
       "'wordId' = 6 out of range 0..5"},
      {Dbow2Yaml(head, "",
                 YamlWord(0, 6) + YamlWord(1, 1) + YamlWord(2, 8) + YamlWord(3, 4) + YamlWord(4, 7) + YamlWord(5, 5)),
       "word 1 is on node 1, which is not a leaf"},
      {Dbow2Yaml(head, "",
                 YamlWord(0, 6) + YamlWord(1, 6) + YamlWord(2, 8) + YamlWord(3, 4) + YamlWord(4, 7) + YamlWord(5, 5)),
       "node 6 has two words"},
      {Dbow2Yaml(head, "", YamlWord(0, 6) + YamlWord(1, 2) + YamlWord(2, 8) + YamlWord(3, 4) + YamlWord(4, 7)),
       "leaf node 5 has no word"},
      // A cycle (1 <-> 3) leaves nodes unreachable from the root.
      {Dbow2Yaml(head, YamlNode(1, 3, "0.", Bytes(0x00)) + n2 + YamlNode(3, 1, "0.", Bytes(0xFF)) + n7 + rest, words),
       "not reachable from the root"},
      {Dbow2Yaml("   k: 2\n   L: 2\n   scoringType: 0\n   weightingType: 0\n"), "more than k = 2"},
      {Dbow2Yaml("   k: 3\n   L: 1\n   scoringType: 0\n   weightingType: 0\n"), "deeper than L = 1"},
  };
  for (const Case& c : cases) {
    const std::string path = Write("bad.yml", c.text);
    ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path, c.expected});
  }
}

TEST_F(Dbow2Errors, ATruncatedOrCorruptedGzipFileIsAFormatErrorNamingTheFile) {
  const std::string gz = GzipStored(Dbow2Yaml());
  const std::string truncated = Write("truncated.yml.gz", gz.substr(0, gz.size() / 2));
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(truncated); }), {truncated, "truncated gzip"});
  std::string corrupt = gz;
  corrupt[gz.size() / 2] ^= 0x20;  // stored data: only the CRC catches it
  const std::string corrupted = Write("corrupt.yml.gz", corrupt);
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(corrupted); }), {corrupted, "corrupt gzip"});
  const std::string junk = Write("junk.yml.gz", gz + "junk");
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(junk); }),
                    {junk, "after the end of the gzip stream"});
}

// A gzip bomb (a member that inflates 1 MiB of zeros from ~1 KiB, repeated) is refused once it
// inflates past 64 times its size (64 MiB at least), not after 4 GiB of memory.
TEST_F(Dbow2Errors, AGzipBombIsRefusedBeforeItExhaustsMemory) {
  std::string member(compressBound(1 << 20) + 64, '\0');
  z_stream zs{};
  ASSERT_EQ(deflateInit2(&zs, Z_BEST_COMPRESSION, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY), Z_OK);
  const std::string zeros(1 << 20, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(zeros.data()));
  zs.avail_in = static_cast<uInt>(zeros.size());
  zs.next_out = reinterpret_cast<Bytef*>(member.data());
  zs.avail_out = static_cast<uInt>(member.size());
  ASSERT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  member.resize(zs.total_out);
  deflateEnd(&zs);
  std::string bomb;
  for (int i = 0; i < 200; ++i) bomb += member;  // ~200 KiB inflating to 200 MiB
  const std::string path = Write("bomb.yml.gz", bomb);
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }),
                    {path, "gzip content inflates to more than 64 MiB", "refusing to load it"});
}

TEST_F(Dbow2Errors, NoTruncationOfAYmlFileCrashesOrThrowsAnythingButFormatError) {
  const std::string text = Dbow2Yaml();
  const std::string path = Path("fuzz.yml");
  for (std::size_t size = 0; size < text.size(); size += 7) {
    WriteBytes(path, text.substr(0, size));
    try {
      internal::ReadDbow2Yaml(path);
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

// --- DBoW2 YAML export --------------------------------------------------------------------------

using Dbow2Export = FormatsTest;

TEST_F(Dbow2Export, TheFileHasDbow2sLayoutReadableByOpenCv) {
  const Vocabulary v = TrainSmall(3, 2, WeightingType::kTfIdf, ScoringType::kL1, 5);
  const std::string path = Path("voc.yml");
  v.Save(path);
  EXPECT_EQ(ReadBytes(path).rfind("%YAML", 0), 0u);
  cv::FileStorage fs(path, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  const cv::FileNode voc = fs["vocabulary"];
  EXPECT_EQ(static_cast<int>(voc["k"]), 3);
  EXPECT_EQ(static_cast<int>(voc["L"]), 2);
  EXPECT_EQ(static_cast<int>(voc["scoringType"]), 0);
  EXPECT_EQ(static_cast<int>(voc["weightingType"]), 0);
  ASSERT_EQ(voc["nodes"].size(), v.num_nodes() - 1);  // root not listed
  ASSERT_EQ(voc["words"].size(), v.num_words());
  const cv::FileNode first = *voc["nodes"].begin();
  EXPECT_EQ(static_cast<int>(first["nodeId"]), 1);
  EXPECT_EQ(static_cast<int>(first["parentId"]), 0);
  EXPECT_TRUE(first["weight"].isReal());
  // FORB::toString: 32 decimal values, each followed by a space.
  const std::string descriptor = static_cast<std::string>(first["descriptor"]);
  std::string expected;
  for (int b = 0; b < 32; ++b) expected += std::to_string(v.node_descriptor(1).Byte(b)) + " ";
  EXPECT_EQ(descriptor, expected);
  const cv::FileNode word = *voc["words"].begin();
  EXPECT_EQ(static_cast<int>(word["wordId"]), 0);
  EXPECT_EQ(static_cast<NodeId>(static_cast<int>(word["nodeId"])), v.node_of_word(0));
}

TEST_F(Dbow2Export, AYmlGzFileIsGzipCompressed) {
  const Vocabulary v = TrainSmall(3, 2, WeightingType::kTfIdf, ScoringType::kL1, 6);
  const std::string path = Path("voc.yml.gz");
  v.Save(path);
  const std::string bytes = ReadBytes(path);
  ASSERT_GE(bytes.size(), 2u);
  EXPECT_EQ(static_cast<unsigned char>(bytes[0]), 0x1f);
  EXPECT_EQ(static_cast<unsigned char>(bytes[1]), 0x8b);
  cv::FileStorage fs(path, cv::FileStorage::READ);  // OpenCV (hence DBoW2) reads it too
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(fs["vocabulary"]["nodes"].size(), v.num_nodes() - 1);
}

// --- round trips --------------------------------------------------------------------------------

class VocabularyRoundTrip : public FormatsTest, public ::testing::WithParamInterface<std::string> {
 protected:
  Vocabulary SaveAndLoad(const Vocabulary& v) {
    const std::string path = Path("voc." + GetParam());
    v.Save(path);
    return Vocabulary::Load(path);
  }
};

void ExpectSameTransforms(const Vocabulary& a, const Vocabulary& b) {
  for (std::uint64_t image = 0; image < 5; ++image) {
    const std::vector<Descriptor256> descriptors = RandomDescriptors(60, 100 + image);
    BowVector bow_a, bow_b;
    FeatureVector fv_a, fv_b;
    a.Transform(descriptors, 1, &bow_a, &fv_a);
    b.Transform(descriptors, 1, &bow_b, &fv_b);
    EXPECT_EQ(bow_a, bow_b);
    EXPECT_EQ(fv_a, fv_b);
  }
}

TEST_P(VocabularyRoundTrip, SavingAndLoadingATrainedVocabularyGivesAnEqualOneWithIdenticalTransforms) {
  const Vocabulary v = TrainSmall(4, 3, WeightingType::kTfIdf, ScoringType::kL1, 1);
  const Vocabulary back = SaveAndLoad(v);
  EXPECT_EQ(back, v);
  EXPECT_EQ(back.checksum(), v.checksum());
  ExpectSameTransforms(v, back);
}

TEST_P(VocabularyRoundTrip, EveryWeightingAndScoringSurvives) {
  const std::pair<WeightingType, ScoringType> combos[] = {
      {WeightingType::kTf, ScoringType::kL2},          {WeightingType::kIdf, ScoringType::kChiSquare},
      {WeightingType::kBinary, ScoringType::kKL},      {WeightingType::kTfIdf, ScoringType::kBhattacharyya},
      {WeightingType::kIdf, ScoringType::kDotProduct},
  };
  std::uint64_t seed = 10;
  for (const auto& [weighting, scoring] : combos) {
    const Vocabulary v = TrainSmall(3, 2, weighting, scoring, seed++);
    const Vocabulary back = SaveAndLoad(v);
    EXPECT_EQ(back.weighting(), weighting);
    EXPECT_EQ(back.scoring(), scoring);
    EXPECT_EQ(back, v);
  }
}

TEST_P(VocabularyRoundTrip, ArbitraryDoubleWeightsSurviveBitForBit) {
  const Vocabulary v = internal::MakeSyntheticVocabulary(4, 3, 77);
  const Vocabulary back = SaveAndLoad(v);
  EXPECT_EQ(back, v);
  ExpectSameTransforms(v, back);
}

TEST_P(VocabularyRoundTrip, SavingOverAnExistingFileReplacesItAndLeavesNoTemporary) {
  const std::string path = Path("voc." + GetParam());
  TrainSmall(3, 2, WeightingType::kTfIdf, ScoringType::kL1, 2).Save(path);
  const Vocabulary second = TrainSmall(4, 2, WeightingType::kTf, ScoringType::kL2, 3);
  second.Save(path);
  EXPECT_EQ(Vocabulary::Load(path), second);
  for (const auto& entry : fs::directory_iterator(dir_)) EXPECT_EQ(entry.path().string(), path);
}

INSTANTIATE_TEST_SUITE_P(AllFormats, VocabularyRoundTrip, ::testing::Values("ldv", "txt", "yml", "yml.gz"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           std::string name = info.param;
                           for (char& c : name)
                             if (c == '.') c = '_';
                           return name;
                         });

using FormatConversion = FormatsTest;

TEST_F(FormatConversion, AVocabularyConvertedThroughEveryFormatComesBackEqual) {
  const Vocabulary v = TrainSmall(5, 2, WeightingType::kTfIdf, ScoringType::kL1, 4);
  Vocabulary current = v;
  for (const char* name : {"a.txt", "b.yml.gz", "c.yml", "d.ldv", "e.txt"}) {
    current.Save(Path(name));
    current = Vocabulary::Load(Path(name));
  }
  EXPECT_EQ(current, v);
}

TEST_F(FormatConversion, AnUnknownExtensionIsRefusedNamingTheFile) {
  const Vocabulary v = TrainSmall(3, 2, WeightingType::kTfIdf, ScoringType::kL1, 4);
  const std::string path = Path("voc.json");
  ExpectContainsAll(MessageOf<InvalidArgumentError>([&] { v.Save(path); }), {path});
  EXPECT_FALSE(fs::exists(path));
}

TEST_F(FormatConversion, SavingAnEmptyVocabularyIsRefused) {
  for (const char* name : {"a.txt", "b.yml", "c.ldv"}) {
    const std::string path = Path(name);
    ExpectContainsAll(MessageOf<InvalidArgumentError>([&] { Vocabulary().Save(path); }), {path});
  }
}

// --- binary .ldv errors -------------------------------------------------------------------------

class BinaryErrors : public FormatsTest {
 protected:
  // A small saved vocabulary's bytes.
  std::string SavedBytes() {
    const std::string path = Path("good.ldv");
    TrainSmall(3, 2, WeightingType::kTfIdf, ScoringType::kL1, 9).Save(path);
    return ReadBytes(path);
  }
  std::string LoadError(const std::string& name, const std::string& bytes) {
    const std::string path = Write(name, bytes);
    return MessageOf<FormatError>([&] { internal::ReadBinaryVocabulary(path); });
  }
};

template <typename T>
void Poke(std::string* bytes, std::size_t offset, T value) {
  std::memcpy(bytes->data() + offset, &value, sizeof(value));
}

// Header offsets (see binary_format.cc).
constexpr std::size_t kVersionOffset = 8, kDescriptorTypeOffset = 12, kDescriptorBytesOffset = 16,
                      kWeightingOffset = 28, kNodeCountOffset = 40, kHeaderSize = 64;

TEST_F(BinaryErrors, AMissingFileIsAnIoErrorNamingTheFile) {
  const std::string path = Path("missing.ldv");
  ExpectContainsAll(MessageOf<IoError>([&] { Vocabulary::Load(path); }), {path});
  ExpectContainsAll(MessageOf<IoError>([&] { internal::ReadBinaryVocabulary(path); }), {path});
}

TEST_F(BinaryErrors, AnEmptyFileIsAFormatErrorNamingTheFile) {
  const std::string path = Write("empty.ldv", "");
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path, "empty"});
  ExpectContainsAll(LoadError("empty.ldv", ""), {path, "truncated"});
}

TEST_F(BinaryErrors, ATruncatedFileIsAFormatErrorNamingTheFile) {
  const std::string bytes = SavedBytes();
  ExpectContainsAll(LoadError("short.ldv", bytes.substr(0, 40)), {Path("short.ldv"), "truncated"});
  ExpectContainsAll(LoadError("cut.ldv", bytes.substr(0, bytes.size() - 20)),
                    {Path("cut.ldv"), "does not match the file size"});
  const std::string path = Write("cut2.ldv", bytes.substr(0, bytes.size() - 1));
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path});
}

TEST_F(BinaryErrors, AWrongMagicIsAFormatErrorNamingTheFile) {
  std::string bytes = SavedBytes();
  bytes[1] = 'X';
  ExpectContainsAll(LoadError("magic.ldv", bytes), {Path("magic.ldv"), "bad magic"});
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(Path("magic.ldv")); }),
                    {Path("magic.ldv"), "unrecognised vocabulary format"});
}

TEST_F(BinaryErrors, AnotherVersionIsAFormatErrorNamingTheVersion) {
  std::string bytes = SavedBytes();
  Poke<std::uint32_t>(&bytes, kVersionOffset, 2);
  const std::string path = Write("version.ldv", bytes);
  ExpectContainsAll(MessageOf<FormatError>([&] { Vocabulary::Load(path); }), {path, "version 2 not supported"});
}

TEST_F(BinaryErrors, AnotherDescriptorTypeIsAFormatError) {
  std::string bytes = SavedBytes();
  Poke<std::uint32_t>(&bytes, kDescriptorTypeOffset, 2);
  ExpectContainsAll(LoadError("type.ldv", bytes), {Path("type.ldv"), "descriptor type 2"});
  bytes = SavedBytes();
  Poke<std::uint32_t>(&bytes, kDescriptorBytesOffset, 64);
  ExpectContainsAll(LoadError("bytes.ldv", bytes), {Path("bytes.ldv"), "64-byte descriptors"});
}

TEST_F(BinaryErrors, AnUnknownWeightingIsAFormatError) {
  std::string bytes = SavedBytes();
  Poke<std::uint32_t>(&bytes, kWeightingOffset, 9);
  ExpectContainsAll(LoadError("weighting.ldv", bytes), {Path("weighting.ldv"), "unknown weighting"});
}

TEST_F(BinaryErrors, HeaderCountsThatDoNotMatchTheFileSizeAreAFormatError) {
  const std::string good = SavedBytes();
  for (const std::int64_t delta : {+1, -1}) {
    std::string bytes = good;
    std::uint64_t count = 0;
    std::memcpy(&count, bytes.data() + kNodeCountOffset, 8);
    Poke<std::uint64_t>(&bytes, kNodeCountOffset, count + static_cast<std::uint64_t>(delta));
    ExpectContainsAll(LoadError("count.ldv", bytes), {Path("count.ldv"), "header does not match the file size"});
  }
  std::string huge = good;  // must be refused before anything is allocated
  Poke<std::uint64_t>(&huge, kNodeCountOffset, std::uint64_t{1} << 40);
  ExpectContainsAll(LoadError("huge.ldv", huge), {Path("huge.ldv"), "header does not match the file size"});
}

TEST_F(BinaryErrors, ACorruptedByteIsAChecksumMismatch) {
  const std::string good = SavedBytes();
  for (std::size_t offset : {kHeaderSize + 5, good.size() / 2, good.size() - 12, good.size() - 1}) {
    std::string bytes = good;
    bytes[offset] ^= 0x10;
    ExpectContainsAll(LoadError("corrupt.ldv", bytes), {Path("corrupt.ldv"), "checksum mismatch"});
  }
}

TEST_F(BinaryErrors, ATreeThatIsInconsistentUnderAValidChecksumIsStillRefused) {
  // Rewrite the root's child count and recompute the checksum the way the writer does.
  std::string bytes = SavedBytes();
  std::uint64_t n = 0, w = 0;
  std::memcpy(&n, bytes.data() + kNodeCountOffset, 8);
  std::memcpy(&w, bytes.data() + kNodeCountOffset + 8, 8);
  auto padded = [](std::uint64_t b) { return (b + 7) / 8 * 8; };
  const std::size_t child_count_offset = kHeaderSize + padded(n * 32) + 2 * padded(n * 4);
  Poke<std::uint16_t>(&bytes, child_count_offset, 1);
  internal::Hasher hasher;
  std::size_t offset = 0;
  auto feed = [&](std::uint64_t size) {
    hasher.Update(bytes.data() + offset, size);
    offset += size;
  };
  feed(kHeaderSize);
  for (std::uint64_t size : {n * 32, n * 4, n * 4, n * 2, n * 4, w * 4, w * 8}) {
    feed(size);
    feed(padded(size) - size);
  }
  ASSERT_EQ(offset + 8, bytes.size());
  Poke<std::uint64_t>(&bytes, offset, hasher.Finish());
  ExpectContainsAll(LoadError("tree.ldv", bytes), {Path("tree.ldv"), "invalid vocabulary tree"});
}

TEST_F(BinaryErrors, EveryTruncationAndEverySingleBitFlipIsAFormatError) {
  const std::string good = SavedBytes();
  const std::string path = Path("fuzz.ldv");
  auto expect_refused = [&](const std::string& bytes, const std::string& what) {
    WriteBytes(path, bytes);
    try {
      internal::ReadBinaryVocabulary(path);
      ADD_FAILURE() << what << " was accepted";
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  };
  for (std::size_t size = 0; size < good.size(); size += 3)
    expect_refused(good.substr(0, size), "truncation to " + std::to_string(size));
  for (std::size_t i = 0; i < good.size(); ++i) {
    std::string bytes = good;
    bytes[i] ^= static_cast<char>(1 << (i % 8));
    expect_refused(bytes, "bit flip at byte " + std::to_string(i));
  }
}

// --- synthetic vocabularies ----------------------------------------------------------------------

TEST(SyntheticVocabulary, IsACompleteTreeWithKToTheLWordsAndTheSameForTheSameSeed) {
  const Vocabulary v = internal::MakeSyntheticVocabulary(3, 4, 1);
  EXPECT_EQ(v.num_nodes(), 1u + 3 + 9 + 27 + 81);
  EXPECT_EQ(v.num_words(), 81u);
  for (WordId w = 0; w < v.num_words(); ++w) {
    EXPECT_EQ(v.depth(v.node_of_word(w)), 4);
    EXPECT_GE(v.word_weight(w), 0.5);
    EXPECT_LT(v.word_weight(w), 10.0);
  }
  EXPECT_EQ(internal::MakeSyntheticVocabulary(3, 4, 1), v);
  EXPECT_FALSE(internal::MakeSyntheticVocabulary(3, 4, 2) == v);
}

TEST(SyntheticVocabulary, RefusesShapesOutOfRange) {
  EXPECT_THROW(internal::MakeSyntheticVocabulary(1, 3, 0), InvalidArgumentError);
  EXPECT_THROW(internal::MakeSyntheticVocabulary(3, 0, 0), InvalidArgumentError);
  EXPECT_THROW(internal::MakeSyntheticVocabulary(255, 16, 0), InvalidArgumentError);
}

}  // namespace
}  // namespace loopdetect
