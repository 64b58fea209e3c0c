// The vocabulary tree database's query (flat word-ordered postings with room to grow, overflow
// vectors, layouts renewed as the database grows, each re-layout spread over the adds that follow
// it) against two oracles on random databases: the
// query as it was before (tools/reference_query.h: a vector of postings per word) and a brute-force
// scorer over the stored bags that sums each frame's terms in the query's word order and ranks
// every frame. Both must agree exactly: the same frames in the same order, the same scores bit
// for bit.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/random.h"
#include "loopdetect/database.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "test/test_util.h"
#include "tools/reference_query.h"

namespace loopdetect {
namespace {

std::shared_ptr<const Vocabulary> SyntheticVocabulary(int levels, ScoringType scoring) {
  Vocabulary v = internal::MakeSyntheticVocabulary(10, levels, 7);
  VocabularyAccess::scoring(v) = scoring;
  return std::make_shared<const Vocabulary>(std::move(v));
}

// A random bag: `words` draws skewed towards low word ids (so that some posting lists are long
// and overflow their room), sorted and unique unless `messy` (then in draw order, repeats kept,
// and now and then a zero weight), weights in (0, 1].
BowVector RandomBag(internal::Random* rng, std::size_t num_words, int words, bool messy) {
  BowVector bow;
  for (int i = 0; i < words; ++i) {
    const double u = rng->Uniform();
    const auto word = static_cast<WordId>(static_cast<double>(num_words) * u * u * u);
    double weight = 1e-3 + rng->Uniform();
    if (messy && rng->Below(10) == 0) weight = 0.0;
    bow.entries.push_back({word, weight});
  }
  if (!messy) {
    std::sort(bow.entries.begin(), bow.entries.end(), [](const BowEntry& a, const BowEntry& b) { return a.word < b.word; });
    bow.entries.erase(std::unique(bow.entries.begin(), bow.entries.end(), [](const BowEntry& a, const BowEntry& b) { return a.word == b.word; }),
                      bow.entries.end());
  }
  return bow;
}

// Brute force: every frame's score from its stored bag (weights rounded to float as the index
// stores them), the terms added in the query's order, then every frame ranked.
std::vector<QueryResult> BruteForceL1(const std::vector<BowVector>& frames, const BowVector& query, int max_results, std::int64_t max_frame) {
  std::vector<QueryResult> all;
  for (std::size_t f = 0; f < frames.size() && static_cast<std::int64_t>(f) <= max_frame; ++f) {
    double sum = 0.0;
    for (const BowEntry& q : query.entries) {
      if (q.weight <= 0.0) continue;
      for (const BowEntry& d : frames[f].entries)
        if (d.word == q.word) sum += std::min(q.weight, static_cast<double>(static_cast<float>(d.weight)));
    }
    if (sum != 0.0) all.push_back({static_cast<FrameId>(f), sum});
  }
  std::sort(all.begin(), all.end(), [](const QueryResult& a, const QueryResult& b) {
    return a.score > b.score || (a.score == b.score && a.frame < b.frame);
  });
  if (max_results >= 0 && all.size() > static_cast<std::size_t>(max_results)) all.resize(static_cast<std::size_t>(max_results));
  return all;
}

class DatabaseQueryTest : public ::testing::TestWithParam<ScoringType> {};

// Grows a database to 2500 frames (about 20 layouts of the flat arrays, with overflow in between),
// querying after every few additions with random limits, against the reference query.
TEST_P(DatabaseQueryTest, EqualsTheVectorPerWordQueryBitForBitAsTheDatabaseGrows) {
  const auto vocabulary = SyntheticVocabulary(3, GetParam());  // 1000 words: long lists
  Database db(vocabulary, 1);
  cli::ReferenceQueryIndex reference(vocabulary->num_words(), vocabulary->scoring());
  internal::Random rng(11);
  std::size_t compared = 0, nonempty = 0;
  for (int frame = 0; frame < 2500; ++frame) {
    const bool messy = rng.Below(50) == 0;
    const BowVector bow = RandomBag(&rng, vocabulary->num_words(), static_cast<int>(rng.Below(60)), messy);
    db.Add(bow, FeatureVector{});
    reference.Add(bow);
    if (frame % 7 != 0) continue;
    for (int q = 0; q < 3; ++q) {
      const BowVector query = RandomBag(&rng, vocabulary->num_words(), 1 + static_cast<int>(rng.Below(80)), rng.Below(8) == 0);
      const int max_results = rng.Below(4) == 0 ? 1 << 20 : 1 + static_cast<int>(rng.Below(60));
      const std::int64_t max_frame = rng.Below(3) == 0 ? frame : static_cast<std::int64_t>(rng.Below(frame + 30)) - 10;
      const auto got = db.Query(query, max_results, max_frame);
      const auto expected = reference.Query(query, max_results, max_frame);
      ASSERT_EQ(got, expected) << "frame " << frame << ", max_frame " << max_frame << ", max_results " << max_results;
      ++compared;
      nonempty += !got.empty();
    }
  }
  EXPECT_GT(compared, 1000u);
  EXPECT_GT(nonempty, compared / 2);
}

// A re-layout moves the index word by word over the adds after it starts; queries read the moved
// words from the new arrays and the others from the old ones. Queried after every add while one
// is in progress (and after the add that ends it), with random limits, against the reference;
// the bags read back at those points are the bags added.
TEST_P(DatabaseQueryTest, EqualsTheVectorPerWordQueryAtEveryAddOfEveryRelayout) {
  const auto vocabulary = SyntheticVocabulary(3, GetParam());  // 1000 words
  Database db(vocabulary, 1);
  cli::ReferenceQueryIndex reference(vocabulary->num_words(), vocabulary->scoring());
  std::vector<BowVector> added;
  internal::Random rng(31);
  int relayouts = 0, adds_in_relayout = 0, longest_relayout = 0;
  std::size_t compared = 0, nonempty = 0;
  bool was_in_progress = false;
  for (int frame = 0; frame < 8000; ++frame) {
    const BowVector bow = RandomBag(&rng, vocabulary->num_words(), static_cast<int>(rng.Below(70)), rng.Below(50) == 0);
    db.Add(bow, FeatureVector{});
    reference.Add(bow);
    added.push_back(bow);
    const bool in_progress = db.relayout_in_progress();
    if (in_progress && !was_in_progress) {
      ++relayouts;
      adds_in_relayout = 0;
    }
    if (in_progress) longest_relayout = std::max(longest_relayout, ++adds_in_relayout);
    if (in_progress || was_in_progress) {
      for (int q = 0; q < 3; ++q) {
        const BowVector query = RandomBag(&rng, vocabulary->num_words(), 1 + static_cast<int>(rng.Below(80)), rng.Below(8) == 0);
        const int max_results = rng.Below(4) == 0 ? 1 << 20 : 1 + static_cast<int>(rng.Below(60));
        const std::int64_t max_frame = rng.Below(3) == 0 ? frame : static_cast<std::int64_t>(rng.Below(frame + 30)) - 10;
        const auto got = db.Query(query, max_results, max_frame);
        ASSERT_EQ(got, reference.Query(query, max_results, max_frame))
            << "frame " << frame << (in_progress ? " (re-layout in progress)" : " (re-layout just ended)") << ", max_frame " << max_frame;
        ++compared;
        nonempty += !got.empty();
      }
      const auto f = static_cast<FrameId>(rng.Below(added.size()));
      const BowVector& bag = added[f];
      if (bag.entries.empty() || std::is_sorted(bag.entries.begin(), bag.entries.end(), [](const BowEntry& a, const BowEntry& b) {
            return a.word <= b.word;  // clean bags only: a repeated word reads back its first weight
          })) {
        const BowVector read = db.bow(f);
        ASSERT_EQ(read.entries.size(), bag.entries.size()) << f;
        for (std::size_t i = 0; i < read.entries.size(); ++i) {
          ASSERT_EQ(read.entries[i].word, bag.entries[i].word) << f;
          ASSERT_EQ(read.entries[i].weight, static_cast<double>(static_cast<float>(bag.entries[i].weight))) << f;
        }
      }
    }
    was_in_progress = in_progress;
  }
  EXPECT_GE(relayouts, 5);           // 11
  EXPECT_GE(longest_relayout, 20);  // spread over adds, not done in one (34)
  EXPECT_GT(compared, 300u);
  EXPECT_GT(nonempty, compared / 2);
}

// The vocabulary's own bags (tf-idf, normalised), queried with the detector's limits.
TEST_P(DatabaseQueryTest, EqualsTheVectorPerWordQueryOnTransformedImages) {
  const auto images = test::ClusteredImages(30, 120, 400, 5);
  const auto vocabulary = SyntheticVocabulary(4, GetParam());
  Database db(vocabulary, 1);
  cli::ReferenceQueryIndex reference(vocabulary->num_words(), vocabulary->scoring());
  std::vector<BowVector> bows;
  for (const auto& image : images) bows.push_back(vocabulary->Transform(image));
  for (int round = 0; round < 10; ++round)
    for (std::size_t i = 0; i < bows.size(); ++i) {
      db.Add(bows[i], FeatureVector{});
      reference.Add(bows[i]);
      const BowVector& query = bows[(i * 17 + static_cast<std::size_t>(round)) % bows.size()];
      const auto last = static_cast<std::int64_t>(db.size()) - 21;
      ASSERT_EQ(db.Query(query, 50, last), reference.Query(query, 50, last)) << db.size();
    }
}

INSTANTIATE_TEST_SUITE_P(EveryScoring, DatabaseQueryTest,
                         ::testing::Values(ScoringType::kL1, ScoringType::kL2, ScoringType::kChiSquare, ScoringType::kKL,
                                           ScoringType::kBhattacharyya, ScoringType::kDotProduct),
                         [](const ::testing::TestParamInfo<ScoringType>& info) {
                           std::string name = ToString(info.param);
                           for (char& c : name) if (c == '-') c = '_';
                           return name;
                         });

TEST(DatabaseQuery, EqualsABruteForceRankingOfEveryFrame) {
  const auto vocabulary = SyntheticVocabulary(3, ScoringType::kL1);
  Database db(vocabulary, 1);
  std::vector<BowVector> frames;
  internal::Random rng(23);
  for (int frame = 0; frame < 1500; ++frame) {
    frames.push_back(RandomBag(&rng, vocabulary->num_words(), static_cast<int>(rng.Below(50)), rng.Below(40) == 0));
    db.Add(frames.back(), FeatureVector{});
    if (frame % 37 != 0) continue;
    const BowVector query = RandomBag(&rng, vocabulary->num_words(), 1 + static_cast<int>(rng.Below(60)), rng.Below(6) == 0);
    const int max_results = 1 + static_cast<int>(rng.Below(100));
    const std::int64_t max_frame = static_cast<std::int64_t>(rng.Below(frame + 5));
    ASSERT_EQ(db.Query(query, max_results, max_frame), BruteForceL1(frames, query, max_results, max_frame)) << frame;
  }
}

// Each frame's bag read back from the index (wherever its postings are: in place, in overflow,
// after a layout) is the bag added, weights rounded to float; a saved and loaded database (one
// layout of everything) answers identically.
TEST(DatabaseQuery, BagsReadBackAndSavedDatabasesAnswerIdentically) {
  const auto vocabulary = SyntheticVocabulary(3, ScoringType::kL1);
  Database db(vocabulary, 1);
  std::vector<BowVector> frames;
  internal::Random rng(29);
  for (int frame = 0; frame < 1200; ++frame) {
    frames.push_back(RandomBag(&rng, vocabulary->num_words(), static_cast<int>(rng.Below(50)), false));
    db.Add(frames.back(), FeatureVector{});
  }
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const BowVector read = db.bow(static_cast<FrameId>(f));
    ASSERT_EQ(read.entries.size(), frames[f].entries.size()) << f;
    for (std::size_t i = 0; i < read.entries.size(); ++i) {
      EXPECT_EQ(read.entries[i].word, frames[f].entries[i].word);
      EXPECT_EQ(read.entries[i].weight, static_cast<double>(static_cast<float>(frames[f].entries[i].weight)));
    }
  }
  EXPECT_THROW(db.bow(static_cast<FrameId>(frames.size())), std::out_of_range);
  test::TempDir dir;
  const std::string path = dir.file("database_query.lddb");
  db.Save(path);
  const Database loaded = Database::Load(path, vocabulary);
  for (int q = 0; q < 40; ++q) {
    const BowVector query = RandomBag(&rng, vocabulary->num_words(), 1 + static_cast<int>(rng.Below(60)), false);
    const std::int64_t last = static_cast<std::int64_t>(rng.Below(frames.size() + 10));
    EXPECT_EQ(loaded.Query(query, 50, last), db.Query(query, 50, last));
  }
}

// A database serialised while a re-layout is in progress: the bytes are the documented format of
// the bags added (written here field by field), and the database loaded from them answers as a
// brute-force ranking of those bags.
TEST(DatabaseQuery, SerializedDuringARelayoutTheBytesAreThoseOfTheBagsAdded) {
  const auto vocabulary = SyntheticVocabulary(4, ScoringType::kL1);  // 10000 words
  Database db(vocabulary, 1);
  std::vector<BowVector> frames;
  internal::Random rng(37);
  int checked = 0;
  for (int frame = 0; frame < 3000 && checked < 12; ++frame) {
    frames.push_back(RandomBag(&rng, vocabulary->num_words(), static_cast<int>(rng.Below(200)), false));
    db.Add(frames.back(), FeatureVector{});
    if (!db.relayout_in_progress() || rng.Below(4) != 0) continue;
    ++checked;
    internal::BinaryWriter expected;
    expected.Put<std::uint64_t>(vocabulary->checksum());
    expected.Put<std::int32_t>(1);
    expected.Put<std::uint64_t>(frames.size());
    for (const BowVector& bag : frames) {
      std::vector<WordId> words;
      std::vector<float> weights;
      for (const BowEntry& e : bag.entries) {
        words.push_back(e.word);
        weights.push_back(static_cast<float>(e.weight));
      }
      expected.PutVector(words);
      expected.PutVector(weights);
      for (int empty = 0; empty < 3; ++empty) expected.PutVector(std::vector<std::uint32_t>{});  // the direct index
    }
    internal::BinaryWriter got;
    db.Serialize(&got);
    ASSERT_TRUE(got.buffer() == expected.buffer()) << "frame " << frame;
    internal::BinaryReader in(got.buffer().data(), got.buffer().size(), "serialised database");
    const Database loaded = Database::Deserialize(&in, vocabulary);
    EXPECT_FALSE(loaded.relayout_in_progress());
    for (int q = 0; q < 3; ++q) {
      const BowVector query = RandomBag(&rng, vocabulary->num_words(), 1 + static_cast<int>(rng.Below(200)), false);
      const int max_results = 1 + static_cast<int>(rng.Below(100));
      const std::int64_t last = static_cast<std::int64_t>(rng.Below(frames.size() + 5));
      const auto brute = BruteForceL1(frames, query, max_results, last);
      ASSERT_EQ(db.Query(query, max_results, last), brute) << frame;
      ASSERT_EQ(loaded.Query(query, max_results, last), brute) << frame;
    }
  }
  EXPECT_EQ(checked, 12);
}

TEST(DatabaseQuery, AFrameWithAWordOutsideTheVocabularyIsRefusedWithoutATrace) {
  const auto vocabulary = SyntheticVocabulary(2, ScoringType::kL1);
  Database db(vocabulary, 0);
  BowVector good;
  good.entries = {{3, 0.5}, {7, 0.5}};
  db.Add(good, FeatureVector{});
  BowVector bad;
  bad.entries = {{3, 0.25}, {static_cast<WordId>(vocabulary->num_words()), 0.75}};
  EXPECT_THROW(db.Add(bad, FeatureVector{}), InvalidArgumentError);
  EXPECT_EQ(db.size(), 1u);
  EXPECT_EQ(db.num_postings(), 2u);
  const auto results = db.Query(good, 10, 10);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].frame, 0u);
  EXPECT_EQ(results[0].score, 1.0);  // min(0.5, 0.5) twice
}

}  // namespace
}  // namespace loopdetect
