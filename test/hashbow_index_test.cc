#include "loopdetect/hashbow_index.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/errors.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

Descriptor256 WithBits(std::initializer_list<int> bits) {
  Descriptor256 d;
  for (int b : bits) d.SetBit(b);
  return d;
}

// A descriptor whose bits 0..7 hold `low_byte` (the rest zero).
Descriptor256 LowByte(std::uint8_t low_byte) {
  Descriptor256 d;
  d.words[0] = low_byte;
  return d;
}

HashBowBits Bits(int per_table, std::vector<std::uint16_t> positions) {
  HashBowBits b;
  b.bits_per_table = per_table;
  b.positions = std::move(positions);
  return b;
}

HashBowOptions TrainedOptions(int bits, int tables) {
  HashBowOptions o;
  o.bits = bits;
  o.num_tables = tables;
  o.bit_selection = HashBowBitSelection::kTrained;
  o.group_bits = 0;
  return o;
}

std::string ReadAll(const std::string& path) { return internal::ReadFile(path); }

void WriteAll(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary);
  out << content;
}

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(HashBowCode, MatchesHandComputedCodes) {
  const Descriptor256 d = WithBits({0, 5, 64, 130, 255});
  const std::uint16_t positions[8] = {0, 1, 5, 64, 130, 200, 255, 3};
  // Code bit j = descriptor bit positions[j]: bits 0, 2, 3, 4, 6 set -> 1 + 4 + 8 + 16 + 64.
  EXPECT_EQ(HashBowCode(d, positions, 8), 93u);
  EXPECT_EQ(HashBowCode(d, positions, 4), 13u);  // first 4 positions: 1 + 4 + 8
  EXPECT_EQ(HashBowCode(Descriptor256{}, positions, 8), 0u);
  const std::uint16_t reversed[4] = {255, 130, 64, 5};
  EXPECT_EQ(HashBowCode(d, reversed, 4), 15u);
  const std::uint16_t high[5] = {63, 64, 127, 128, 191};
  EXPECT_EQ(HashBowCode(WithBits({63, 127, 191}), high, 5), 1u + 4u + 16u);
}

TEST(HashBowDescribe, WordsWeightsAndGroupsMatchHandComputedValues) {
  // Two tables over the low byte: table 0 = bits 0..3, table 1 = bits 4..7.
  HashBowOptions o = TrainedOptions(4, 2);
  o.weighting = WeightingType::kTf;
  o.scoring = ScoringType::kL1;
  o.group_bits = 2;
  auto index = MakeHashBowIndex(o, Bits(4, {0, 1, 2, 3, 4, 5, 6, 7}));
  // Low bytes 0x35, 0x35, 0x13: table 0 codes 5, 5, 3; table 1 codes 3, 3, 1 -> words 16+3, 16+1.
  const IndexedFrame f = index->Describe({LowByte(0x35), LowByte(0x35), LowByte(0x13)});
  ASSERT_EQ(f.bow.size(), 4u);
  const std::vector<WordId> words = {3, 5, 17, 19};
  const std::vector<double> weights = {1 / 6.0, 2 / 6.0, 1 / 6.0, 2 / 6.0};  // counts / 6 (L1 norm)
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(f.bow.entries[i].word, words[i]);
    EXPECT_NEAR(f.bow.entries[i].weight, weights[i], 1e-12);
  }
  // Groups = table-0 code bits 0..1: 5 & 3 = 1 (features 0, 1), 3 & 3 = 3 (feature 2).
  EXPECT_EQ(f.groups.nodes, (std::vector<NodeId>{1, 3}));
  EXPECT_EQ(f.groups.offsets, (std::vector<std::uint32_t>{0, 2, 3}));
  EXPECT_EQ(f.groups.feature_indices, (std::vector<std::uint32_t>{0, 1, 2}));
  // group_bits 0: one group with every feature.
  o.group_bits = 0;
  const IndexedFrame g = MakeHashBowIndex(o, Bits(4, {0, 1, 2, 3, 4, 5, 6, 7}))->Describe({LowByte(1), LowByte(2)});
  EXPECT_EQ(g.groups.nodes, (std::vector<NodeId>{0}));
  EXPECT_EQ(g.groups.feature_indices, (std::vector<std::uint32_t>{0, 1}));
  // No descriptor: empty frame, still addable.
  const IndexedFrame empty = index->Describe({});
  EXPECT_TRUE(empty.bow.empty());
  EXPECT_TRUE(empty.groups.nodes.empty());
}

TEST(HashBowDescribe, TfIdfUsesTheSmoothedIdfOfTheFramesAddedSoFar) {
  HashBowOptions o = TrainedOptions(4, 1);
  o.weighting = WeightingType::kTfIdf;
  o.scoring = ScoringType::kL1;
  auto index = MakeHashBowIndex(o, Bits(4, {0, 1, 2, 3}));
  // First frame: N = 0, idf = log(1/1) + 1 = 1 for every word -> plain TF.
  const IndexedFrame first = index->Describe({LowByte(3), LowByte(3), LowByte(7)});
  ASSERT_EQ(first.bow.size(), 2u);
  EXPECT_NEAR(first.bow.entries[0].weight, 2 / 3.0, 1e-12);
  EXPECT_NEAR(first.bow.entries[1].weight, 1 / 3.0, 1e-12);
  index->Add(first);
  // Now N = 1: word 3 in 1 frame -> idf log(2/2) + 1 = 1; word 9 in none -> log(2/1) + 1.
  const IndexedFrame second = index->Describe({LowByte(3), LowByte(9)});
  ASSERT_EQ(second.bow.size(), 2u);
  const double idf9 = std::log(2.0) + 1.0;
  EXPECT_NEAR(second.bow.entries[0].weight, 1.0 / (1.0 + idf9), 1e-12);
  EXPECT_NEAR(second.bow.entries[1].weight, idf9 / (1.0 + idf9), 1e-12);
  index->Add(second);
  // N = 2: word 3 in 2 frames (idf 1), word 7 in 1 (idf log(3/2) + 1), word 9 in 1. Frame 0 is
  // re-weighted with the current IDF: (2/3, 1/3 idf7) / (2/3 + 1/3 idf7). A query holding only
  // word 7 (weight 1) scores L1 = 1 - (|1 - w7| + w3) / 2 = w7 against it.
  const double idf7 = std::log(1.5) + 1.0;
  const double w7 = idf7 / (2.0 + idf7);
  const IndexedFrame seven = index->Describe({LowByte(7)});
  EXPECT_NEAR(index->ScoreAdded(seven, 0), w7, 1e-7);
  const auto results = index->Query(seven, 5, 5);
  ASSERT_EQ(results.size(), 1u);  // frame 1 has no word 7
  EXPECT_EQ(results[0].frame, 0u);
  EXPECT_NEAR(results[0].score, w7, 1e-7);
  // L2 scoring normalises to unit L2 norm; binary weighting gives equal weights.
  o.scoring = ScoringType::kL2;
  o.weighting = WeightingType::kBinary;
  const IndexedFrame b = MakeHashBowIndex(o, Bits(4, {0, 1, 2, 3}))->Describe({LowByte(3), LowByte(3), LowByte(7)});
  ASSERT_EQ(b.bow.size(), 2u);
  EXPECT_NEAR(b.bow.entries[0].weight, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(b.bow.entries[1].weight, std::sqrt(0.5), 1e-12);
}

TEST(HashBowTraining, GreedyEntropyPicksTheKnownBestBits) {
  // 64 descriptors indexed by i: bits 7 and 10 both = bit 0 of i (10 duplicates 7), bit 20 = bit
  // 1 of i, bit 50 = bit 2 of i, bit 40 = 1 iff i % 8 == 0 (a function of 7, 20, 50); others 0.
  std::vector<Descriptor256> training;
  for (int i = 0; i < 64; ++i) {
    Descriptor256 d;
    if (i & 1) d.SetBit(7), d.SetBit(10);
    if (i & 2) d.SetBit(20);
    if (i & 4) d.SetBit(50);
    if (i % 8 == 0) d.SetBit(40);
    training.push_back(d);
  }
  // Step 1: 7, 10, 20, 50 tie at log 2 -> lowest, 7. Step 2: 10 adds nothing, 20 and 50 add log 2
  // -> 20. Step 3: 50. Step 4: nothing adds entropy (10 and 40 are determined) -> lowest, 0.
  const HashBowBits one = TrainHashBowBits(training, 4);
  EXPECT_EQ(one.bits_per_table, 4);
  EXPECT_EQ(one.positions, (std::vector<std::uint16_t>{7, 20, 50, 0}));
  // A second table avoids the first's bits: 10 (log 2), then 40 (given 10: half the descriptors
  // have bit 40 set with probability 1/4), then constant bits 1, 2.
  const HashBowBits two = TrainHashBowBits(training, 4, 2);
  EXPECT_EQ(two.positions, (std::vector<std::uint16_t>{7, 20, 50, 0, 10, 40, 1, 2}));
  EXPECT_THROW(TrainHashBowBits({}, 8), InvalidArgumentError);
  EXPECT_THROW(TrainHashBowBits(training, 3), InvalidArgumentError);
  EXPECT_THROW(TrainHashBowBits(training, 8, 9), InvalidArgumentError);
}

TEST(HashBowTraining, TrainedCodesHaveAtLeastTheEntropyOfRandomCodes) {
  // On clustered descriptors with biased bits, greedy selection must not lose to random bits.
  internal::Random rng(5);
  std::vector<Descriptor256> training;
  for (int i = 0; i < 2000; ++i) {
    Descriptor256 d;
    for (int b = 0; b < 256; ++b)
      if (rng.Below(256) < static_cast<std::uint64_t>(b)) d.SetBit(b);  // bit b set with probability b / 256
    training.push_back(d);
  }
  auto entropy = [&](const HashBowBits& bits) {
    std::map<std::uint32_t, int> counts;
    for (const auto& d : training) ++counts[HashBowCode(d, bits.positions.data(), bits.bits_per_table)];
    double h = 0;
    for (const auto& [code, c] : counts) h -= c / 2000.0 * std::log(c / 2000.0);
    return h;
  };
  const HashBowBits trained = TrainHashBowBits(training, 8);
  for (std::uint64_t seed = 0; seed < 5; ++seed) EXPECT_GE(entropy(trained), entropy(RandomHashBowBits(8, 1, seed)));
  // The most balanced bits are those near 128.
  for (std::uint16_t p : trained.positions) EXPECT_GT(p, 64);
}

TEST(HashBowBitsTest, RandomBitsAreSeededDistinctAndInRange) {
  const HashBowBits a = RandomHashBowBits(16, 3, 42);
  EXPECT_EQ(a, RandomHashBowBits(16, 3, 42));
  EXPECT_NE(a, RandomHashBowBits(16, 3, 43));
  EXPECT_EQ(a.num_tables(), 3);
  EXPECT_NO_THROW(a.Check("a"));
  EXPECT_NE(std::vector<std::uint16_t>(a.positions.begin(), a.positions.begin() + 16),
            std::vector<std::uint16_t>(a.positions.begin() + 16, a.positions.begin() + 32));
}

TEST(HashBowBitsFile, SaveLoadRoundTripAndErrorsNameTheFile) {
  test::TempDir dir;
  const std::string path = dir / "bits.ldhb";
  const HashBowBits bits = RandomHashBowBits(12, 2, 3);
  SaveHashBowBits(bits, path);
  EXPECT_EQ(LoadHashBowBits(path), bits);
  const std::string good = ReadAll(path);

  std::string corrupt = good;
  corrupt[20] ^= 0x40;
  WriteAll(path, corrupt);
  EXPECT_THROW(LoadHashBowBits(path), FormatError);
  EXPECT_NE(ErrorOf([&] { LoadHashBowBits(path); }).find(path), std::string::npos);

  WriteAll(path, good.substr(0, good.size() - 5));
  EXPECT_THROW(LoadHashBowBits(path), FormatError);
  WriteAll(path, good.substr(0, 6));
  EXPECT_THROW(LoadHashBowBits(path), FormatError);
  EXPECT_NE(ErrorOf([&] { LoadHashBowBits(path); }).find("truncated"), std::string::npos);

  std::string magic = good;
  magic[0] = 'X';
  WriteAll(path, magic);
  EXPECT_NE(ErrorOf([&] { LoadHashBowBits(path); }).find("bad magic"), std::string::npos);

  // A correctly sealed file holding invalid positions (a repeated position, one >= 256).
  const char kMagic[8] = {'L', 'D', 'H', 'B', 'I', 'T', 'S', '\x1a'};
  for (const std::vector<std::uint16_t>& positions :
       {std::vector<std::uint16_t>{1, 2, 3, 3}, std::vector<std::uint16_t>{1, 2, 3, 256}, std::vector<std::uint16_t>{1, 2, 3}}) {
    internal::BinaryWriter body;
    body.Put<std::uint32_t>(4);
    body.Put<std::uint32_t>(1);
    body.PutVector(positions);
    WriteAll(path, internal::SealFile(kMagic, 1, body.buffer()));
    EXPECT_THROW(LoadHashBowBits(path), FormatError);
    EXPECT_NE(ErrorOf([&] { LoadHashBowBits(path); }).find(path), std::string::npos);
  }
  EXPECT_THROW(LoadHashBowBits(dir / "missing.ldhb"), IoError);

  // MakeHashBowIndex(options) loads the file of a trained selection and checks its sizes.
  SaveHashBowBits(bits, path);
  HashBowOptions o = TrainedOptions(12, 2);
  o.bits_file = path;
  EXPECT_EQ(MakeHashBowIndex(o)->Description(), MakeHashBowIndex(o, bits)->Description());
  o.num_tables = 1;
  EXPECT_THROW(MakeHashBowIndex(o), InvalidArgumentError);
  o.bits_file.clear();
  EXPECT_THROW(MakeHashBowIndex(o), InvalidArgumentError);
}

TEST(HashBowOptionsTest, CheckListsEveryBadField) {
  EXPECT_NO_THROW(HashBowOptions().Check());
  HashBowOptions o;
  o.bits = 3;
  o.num_tables = 0;
  o.group_bits = 5;
  const std::string message = ErrorOf([&] { o.Check(); });
  EXPECT_NE(message.find("bits must be in 4..24"), std::string::npos) << message;
  EXPECT_NE(message.find("num_tables"), std::string::npos) << message;
  EXPECT_NE(message.find("group_bits"), std::string::npos) << message;
  EXPECT_THROW(o.Check(), InvalidArgumentError);
  o = HashBowOptions();
  o.bits = 25;
  EXPECT_THROW(o.Check(), InvalidArgumentError);
  o = HashBowOptions();
  o.num_tables = 9;
  EXPECT_THROW(o.Check(), InvalidArgumentError);
  o = HashBowOptions();
  o.group_bits = -1;
  EXPECT_THROW(o.Check(), InvalidArgumentError);
  o = HashBowOptions();
  o.scoring = static_cast<ScoringType>(17);
  EXPECT_THROW(MakeHashBowIndex(o), InvalidArgumentError);
  // Explicit bits need the trained selection and matching sizes.
  EXPECT_THROW(MakeHashBowIndex(HashBowOptions(), RandomHashBowBits(12, 1, 0)), InvalidArgumentError);
  EXPECT_THROW(MakeHashBowIndex(TrainedOptions(12, 1), RandomHashBowBits(10, 1, 0)), InvalidArgumentError);
  EXPECT_THROW(MakeHashBowIndex(TrainedOptions(4, 1), Bits(4, {1, 1, 2, 3})), InvalidArgumentError);
  EXPECT_EQ(ParseHashBowBitSelection("Trained"), HashBowBitSelection::kTrained);
  EXPECT_THROW(ParseHashBowBitSelection("learned"), InvalidArgumentError);
}

// --- brute-force oracle -------------------------------------------------------------------

// The definition, computed densely and independently of the index: codes from Bit(), counts per
// word, the smoothed IDF over the frames before, normalisation and the scoring formulas.
struct Oracle {
  HashBowOptions options;
  HashBowBits bits;
  std::vector<std::map<WordId, double>> terms;  // per added frame: word -> stored term (float)

  std::map<WordId, double> Terms(const std::vector<Descriptor256>& descriptors) const {
    std::map<WordId, int> counts;
    const int b = bits.bits_per_table;
    for (const auto& d : descriptors) {
      for (int t = 0; t < bits.num_tables(); ++t) {
        WordId code = 0;
        for (int j = 0; j < b; ++j)
          if (d.Bit(bits.positions[t * b + j])) code += WordId{1} << j;
        ++counts[(static_cast<WordId>(t) << b) + code];
      }
    }
    const bool counted = options.weighting == WeightingType::kTfIdf || options.weighting == WeightingType::kTf;
    std::map<WordId, double> v;
    for (const auto& [w, c] : counts) v[w] = counted ? static_cast<double>(c) / (descriptors.size() * bits.num_tables()) : 1.0;
    return v;
  }
  // Terms x the IDF of the frames added so far, normalised.
  std::map<WordId, double> Weigh(std::map<WordId, double> v) const {
    const bool idf = options.weighting == WeightingType::kTfIdf || options.weighting == WeightingType::kIdf;
    const double n = static_cast<double>(terms.size());
    for (auto& [w, x] : v) {
      int holding = 0;
      for (const auto& frame : terms) holding += static_cast<int>(frame.count(w));
      if (idf) x *= std::log((1.0 + n) / (1.0 + holding)) + 1.0;
    }
    const bool l2 = options.scoring == ScoringType::kL2 || options.scoring == ScoringType::kDotProduct;
    double norm = 0;
    for (const auto& [w, x] : v) norm += l2 ? x * x : x;
    if (l2) norm = std::sqrt(norm);
    for (auto& [w, x] : v) x /= norm;
    return v;
  }
  void Add(const std::vector<Descriptor256>& descriptors) {
    std::map<WordId, double> v = Terms(descriptors);
    for (auto& [w, x] : v) x = static_cast<float>(x);
    terms.push_back(v);
  }
  static double Score(ScoringType s, const std::map<WordId, double>& a, const std::map<WordId, double>& b) {
    std::set<WordId> all;
    for (const auto& [w, x] : a) all.insert(w);
    for (const auto& [w, x] : b) all.insert(w);
    double l1 = 0, dot = 0;
    for (WordId w : all) {
      const double x = a.count(w) ? a.at(w) : 0.0, y = b.count(w) ? b.at(w) : 0.0;
      l1 += std::fabs(x - y);
      dot += x * y;
    }
    if (s == ScoringType::kL1) return 1.0 - 0.5 * l1;
    if (s == ScoringType::kL2) return 1.0 - std::sqrt(std::max(0.0, 1.0 - dot));
    return dot;
  }
  // Frames <= max_frame sharing a word with the query, best first, ties lower id first.
  std::vector<QueryResult> Query(const std::vector<Descriptor256>& descriptors, int max_results, std::int64_t max_frame) const {
    const std::map<WordId, double> q = Weigh(Terms(descriptors));
    std::vector<QueryResult> out;
    for (std::size_t f = 0; f < terms.size() && static_cast<std::int64_t>(f) <= max_frame; ++f) {
      bool shares = false;
      for (const auto& [w, x] : q) shares = shares || terms[f].count(w);
      if (shares) out.push_back({static_cast<FrameId>(f), Score(options.scoring, q, Weigh(terms[f]))});
    }
    std::stable_sort(out.begin(), out.end(), [](const QueryResult& a, const QueryResult& b) { return a.score > b.score; });
    if (out.size() > static_cast<std::size_t>(max_results)) out.resize(max_results);
    return out;
  }
};

struct OracleCase {
  int bits;
  int tables;
  ScoringType scoring;
  WeightingType weighting;
};

class HashBowOracleTest : public ::testing::TestWithParam<OracleCase> {};

TEST_P(HashBowOracleTest, QueryMatchesBruteForceScoringOfEveryFrame) {
  const OracleCase c = GetParam();
  HashBowOptions o;
  o.bits = c.bits;
  o.num_tables = c.tables;
  o.scoring = c.scoring;
  o.weighting = c.weighting;
  o.seed = 11;
  auto index = MakeHashBowIndex(o);
  Oracle oracle{o, RandomHashBowBits(c.bits, c.tables, 11), {}};
  // Clustered descriptors so that frames share words even at 20 bits.
  const auto images = test::ClusteredImages(40, 60, 150, 3);
  for (int k = 0; k < 40; ++k) {
    const IndexedFrame f = index->Describe(images[k]);
    // Query before adding, as the detector does, against frames up to k - 3.
    const auto got = index->Query(f, 10, k - 3);
    const auto want = oracle.Query(images[k], 1000, k - 3);  // all, to see ties past the 10th
    ASSERT_EQ(got.size(), std::min<std::size_t>(10, want.size())) << "frame " << k;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_NEAR(got[i].score, want[i].score, 1e-6) << "frame " << k << " rank " << i;
      // Stored weights are floats (sums off by ~1e-8): frames are compared where no near-tie exists.
      if (std::fabs(want[i].score - (i + 1 < want.size() ? want[i + 1].score : -1.0)) > 1e-6 &&
          std::fabs(want[i].score - (i > 0 ? want[i - 1].score : 2.0)) > 1e-6) {
        EXPECT_EQ(got[i].frame, want[i].frame) << "frame " << k << " rank " << i;
      }
      EXPECT_GT(got[i].score, 0.0);
      if (i > 0) {
        EXPECT_GE(got[i - 1].score, got[i].score);
      }
      EXPECT_LE(got[i].frame, static_cast<FrameId>(std::max(0, k - 3)));
      EXPECT_NEAR(index->ScoreAdded(f, got[i].frame), got[i].score, 1e-6);
    }
    EXPECT_EQ(index->Add(f), static_cast<FrameId>(k));
    oracle.Add(images[k]);
  }
  EXPECT_EQ(index->size(), 40u);
  EXPECT_TRUE(index->Query(index->Describe(images[0]), 10, -1).empty());
  EXPECT_TRUE(index->Query(index->Describe(images[0]), 0, 100).empty());
}

TEST_P(HashBowOracleTest, EachFrameFindsItsOwnEarlierCopyFirst) {
  const OracleCase c = GetParam();
  HashBowOptions o;
  o.bits = c.bits;
  o.num_tables = c.tables;
  o.scoring = c.scoring;
  o.weighting = c.weighting;
  auto index = MakeHashBowIndex(o);
  const auto images = test::ClusteredImages(30, 80, 400, 9);
  for (const auto& image : images) index->Add(index->Describe(image));
  for (std::size_t k = 0; k < images.size(); ++k) {
    const auto results = index->Query(index->Describe(images[k]), 3, 1000);
    ASSERT_FALSE(results.empty());
    EXPECT_EQ(results.front().frame, k);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Configurations, HashBowOracleTest,
    ::testing::Values(OracleCase{8, 1, ScoringType::kL1, WeightingType::kTfIdf}, OracleCase{12, 1, ScoringType::kL2, WeightingType::kTfIdf},
                      OracleCase{10, 2, ScoringType::kDotProduct, WeightingType::kTfIdf},
                      OracleCase{6, 3, ScoringType::kL1, WeightingType::kTf}, OracleCase{12, 1, ScoringType::kL1, WeightingType::kBinary},
                      OracleCase{8, 1, ScoringType::kL2, WeightingType::kIdf},
                      // 20 bits: the hash-map inverted index instead of the flat one.
                      OracleCase{20, 1, ScoringType::kL1, WeightingType::kTfIdf}, OracleCase{24, 2, ScoringType::kL2, WeightingType::kTfIdf}));

TEST(HashBowIndexTest, ScoreAddedEqualsScoreOfTheFrameDescribedNow) {
  HashBowOptions o;
  o.bits = 8;
  auto index = MakeHashBowIndex(o);
  const auto images = test::ClusteredImages(5, 100, 50, 4);
  std::vector<IndexedFrame> frames;
  for (const auto& image : images) {
    frames.push_back(index->Describe(image));
    index->Add(frames.back());
  }
  // Added frames are weighted with the current IDF, i.e. as if described now.
  const IndexedFrame query = index->Describe(images[4]);
  for (FrameId f = 0; f < 5; ++f) {
    EXPECT_NEAR(index->Score(query, index->Describe(images[f])), index->ScoreAdded(query, f), 1e-6);
    EXPECT_EQ(index->Groups(f), frames[f].groups);
  }
  EXPECT_NEAR(index->Score(frames[2], frames[2]), 1.0, 1e-12);
  EXPECT_NEAR(index->ScoreAdded(query, 4), 1.0, 1e-6);
  EXPECT_THROW(index->ScoreAdded(frames[0], 5), InvalidArgumentError);
  EXPECT_GT(index->MemoryBytes(), 5 * 100 * sizeof(float));
  EXPECT_EQ(index->method(), IndexMethod::kHashBow);
}

TEST(HashBowIndexTest, RejectsFramesOfAnotherIndexAndKeepsLargeCodesSparse) {
  HashBowOptions small;
  small.bits = 4;
  small.group_bits = 0;
  HashBowOptions large;
  large.bits = 24;
  large.num_tables = 2;
  auto a = MakeHashBowIndex(small);
  auto b = MakeHashBowIndex(large);
  const auto images = test::ClusteredImages(3, 50, 20, 8);
  EXPECT_THROW(a->Add(b->Describe(images[0])), InvalidArgumentError);  // words >= 16
  // 2 x 2^24 possible words: the inverted index holds only the words seen, not 2^25 slots.
  EXPECT_LT(b->MemoryBytes(), std::size_t{1} << 20);
  for (const auto& image : images) b->Add(b->Describe(image));
  EXPECT_LT(b->MemoryBytes(), std::size_t{1} << 20);
  EXPECT_EQ(b->Query(b->Describe(images[1]), 1, 10).front().frame, 1u);
}

TEST(HashBowIndexTest, DescriptionListsEveryResultChangingParameter) {
  const HashBowOptions base;
  const std::string d = MakeHashBowIndex(base)->Description();
  EXPECT_EQ(d.rfind("hashbow ", 0), 0u) << d;
  auto differs = [&](auto change) {
    HashBowOptions o = base;
    change(o);
    return MakeHashBowIndex(o)->Description() != d;
  };
  EXPECT_TRUE(differs([](HashBowOptions& o) { o.bits = 10; }));
  EXPECT_TRUE(differs([](HashBowOptions& o) { o.seed = 1; }));
  EXPECT_TRUE(differs([](HashBowOptions& o) { o.num_tables = 3; }));
  EXPECT_TRUE(differs([](HashBowOptions& o) { o.scoring = ScoringType::kL2; }));
  EXPECT_TRUE(differs([](HashBowOptions& o) { o.weighting = WeightingType::kTf; }));
  EXPECT_TRUE(differs([](HashBowOptions& o) { o.group_bits = 2; }));
  // Trained bits: the positions' checksum tells two bit files apart.
  const HashBowOptions t = TrainedOptions(4, 1);
  EXPECT_NE(MakeHashBowIndex(t, Bits(4, {0, 1, 2, 3}))->Description(), MakeHashBowIndex(t, Bits(4, {0, 1, 2, 4}))->Description());
}

TEST(HashBowIndexTest, SerializeDeserializeRoundTripAndRefusals) {
  HashBowOptions o;
  o.bits = 10;
  o.num_tables = 2;
  auto a = MakeHashBowIndex(o);
  const auto images = test::ClusteredImages(20, 80, 100, 6);
  for (int k = 0; k < 15; ++k) a->Add(a->Describe(images[k]));
  internal::BinaryWriter out;
  a->Serialize(&out);

  auto b = MakeHashBowIndex(o);
  b->Add(b->Describe(images[19]));  // replaced by the loaded frames
  internal::BinaryReader in(out.buffer().data(), out.buffer().size(), "body");
  b->Deserialize(&in);
  EXPECT_EQ(in.remaining(), 0u);
  ASSERT_EQ(b->size(), 15u);
  for (int k = 15; k < 20; ++k) {
    const IndexedFrame fa = a->Describe(images[k]), fb = b->Describe(images[k]);
    EXPECT_EQ(fa.bow, fb.bow);  // same IDF state
    EXPECT_EQ(a->Query(fa, 20, 100), b->Query(fb, 20, 100));
    a->Add(fa);
    b->Add(fb);
  }
  for (FrameId f = 0; f < 20; ++f) EXPECT_EQ(a->Groups(f), b->Groups(f));

  // Another description: refused, and the index keeps its frames.
  HashBowOptions other = o;
  other.seed = 5;
  auto c = MakeHashBowIndex(other);
  internal::BinaryReader in2(out.buffer().data(), out.buffer().size(), "body");
  const std::string message = ErrorOf([&] { c->Deserialize(&in2); });
  EXPECT_NE(message.find("cannot be loaded"), std::string::npos) << message;
  internal::BinaryReader in3(out.buffer().data(), out.buffer().size(), "body");
  EXPECT_THROW(c->Deserialize(&in3), FormatError);
  // Truncated body.
  for (std::size_t cut : {std::size_t{4}, out.buffer().size() / 2, out.buffer().size() - 1}) {
    internal::BinaryReader in4(out.buffer().data(), cut, "body");
    auto d = MakeHashBowIndex(o);
    EXPECT_THROW(d->Deserialize(&in4), FormatError) << cut;
    EXPECT_EQ(d->size(), 0u);
  }
}

}  // namespace
}  // namespace loopdetect
