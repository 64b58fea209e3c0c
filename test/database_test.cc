#include "loopdetect/database.h"

#include <fstream>

#include <gtest/gtest.h>

#include "loopdetect/core/file_util.h"
#include "loopdetect/errors.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

class DatabaseTest : public ::testing::TestWithParam<ScoringType> {
 protected:
  void SetUp() override {
    images_ = test::ClusteredImages(40, 150, 300, 21);
    VocabularyTrainOptions o;
    o.branching = 6;
    o.levels = 3;
    o.scoring = GetParam();
    vocabulary_ = std::make_shared<Vocabulary>(Vocabulary::Train(images_, o));
  }
  std::vector<std::vector<Descriptor256>> images_;
  std::shared_ptr<Vocabulary> vocabulary_;
};

TEST_P(DatabaseTest, QueryScoresEqualPairwiseScoresAndComeBestFirst) {
  Database db(vocabulary_, 1);
  std::vector<BowVector> bows;
  for (const auto& image : images_) {
    db.Add(image);
    bows.push_back(vocabulary_->Transform(image));
  }
  ASSERT_EQ(db.size(), images_.size());
  const BowVector& query = bows[5];
  const auto results = db.Query(query, 1000, 1000);
  ASSERT_FALSE(results.empty());
  EXPECT_EQ(results.front().frame, 5u);  // itself
  for (std::size_t i = 0; i < results.size(); ++i) {
    if (i > 0) {
      EXPECT_GE(results[i - 1].score, results[i].score);
    }
    // Postings store weights as float: equal to the exact score up to float rounding.
    EXPECT_NEAR(results[i].score, vocabulary_->Score(query, bows[results[i].frame]), 2e-6) << results[i].frame;
  }
}

TEST_P(DatabaseTest, MaxFrameAndMaxResultsLimitTheResults) {
  Database db(vocabulary_, 1);
  for (const auto& image : images_) db.Add(image);
  const BowVector query = vocabulary_->Transform(images_[30]);
  const auto limited = db.Query(query, 1000, 9);
  for (const QueryResult& r : limited) EXPECT_LE(r.frame, 9u);
  const auto top3 = db.Query(query, 3, 1000);
  ASSERT_EQ(top3.size(), 3u);
  const auto all = db.Query(query, 1000, 1000);
  EXPECT_EQ(top3, std::vector<QueryResult>(all.begin(), all.begin() + 3));
  EXPECT_TRUE(db.Query(query, 10, -1).empty());
}

INSTANTIATE_TEST_SUITE_P(EveryScoring, DatabaseTest,
                         ::testing::Values(ScoringType::kL1, ScoringType::kL2, ScoringType::kChiSquare, ScoringType::kKL,
                                           ScoringType::kBhattacharyya, ScoringType::kDotProduct),
                         [](const ::testing::TestParamInfo<ScoringType>& info) {
                           std::string name = ToString(info.param);
                           for (char& c : name) if (c == '-') c = '_';
                           return name;
                         });

class DatabaseFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    images_ = test::ClusteredImages(20, 100, 200, 31);
    VocabularyTrainOptions o;
    o.branching = 5;
    o.levels = 3;
    vocabulary_ = std::make_shared<Vocabulary>(Vocabulary::Train(images_, o));
  }
  std::vector<std::vector<Descriptor256>> images_;
  std::shared_ptr<Vocabulary> vocabulary_;
  test::TempDir dir_;
};

TEST_F(DatabaseFileTest, SaveLoadGivesIdenticalQueriesAndDirectIndex) {
  Database db(vocabulary_, 1);
  for (const auto& image : images_) db.Add(image);
  db.Save(dir_.file("db.lddb"));
  const Database loaded = Database::Load(dir_.file("db.lddb"), vocabulary_);
  ASSERT_EQ(loaded.size(), db.size());
  EXPECT_EQ(loaded.num_postings(), db.num_postings());
  for (FrameId f = 0; f < db.size(); ++f) {
    EXPECT_EQ(loaded.direct_index(f), db.direct_index(f));
    EXPECT_EQ(loaded.bow(f), db.bow(f));
    const BowVector q = vocabulary_->Transform(images_[f]);
    EXPECT_EQ(loaded.Query(q, 50, 100), db.Query(q, 50, 100));
  }
}

TEST_F(DatabaseFileTest, LoadRefusesADatabaseMadeWithAnotherVocabulary) {
  Database db(vocabulary_, 1);
  db.Add(images_[0]);
  db.Save(dir_.file("db.lddb"));
  VocabularyTrainOptions o;
  o.branching = 5;
  o.levels = 3;
  o.seed = 99;
  auto other = std::make_shared<Vocabulary>(Vocabulary::Train(images_, o));
  try {
    Database::Load(dir_.file("db.lddb"), other);
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(dir_.file("db.lddb") + ": database built with another vocabulary (checksum ", 0), 0u)
        << e.what();
  }
}

TEST_F(DatabaseFileTest, CorruptOrTruncatedFilesAreRejectedWithTheFileName) {
  Database db(vocabulary_, 1);
  for (const auto& image : images_) db.Add(image);
  const std::string path = dir_.file("db.lddb");
  db.Save(path);
  const std::string good = internal::ReadFile(path);
  auto expect_format_error = [&](const std::string& content, const std::string& needle) {
    internal::WriteFileAtomically(dir_.file("bad.lddb"), content);
    try {
      Database::Load(dir_.file("bad.lddb"), vocabulary_);
      FAIL() << "expected FormatError containing " << needle;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(dir_.file("bad.lddb")), std::string::npos);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_format_error(good.substr(0, good.size() / 2), "checksum");
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x40;
  expect_format_error(flipped, "checksum");
  std::string magic = good;
  magic[0] = 'X';
  expect_format_error(magic, "bad magic");
  expect_format_error("", "truncated");
  EXPECT_THROW(Database::Load(dir_.file("missing.lddb"), vocabulary_), IoError);
}

TEST(Database, RejectsWordsOutsideTheVocabularyAndBadLevels) {
  const auto images = test::ClusteredImages(5, 50, 20, 41);
  VocabularyTrainOptions o;
  o.branching = 3;
  o.levels = 2;
  auto v = std::make_shared<Vocabulary>(Vocabulary::Train(images, o));
  EXPECT_THROW(Database(v, 2), InvalidArgumentError);
  Database db(v, 0);
  BowVector bad;
  bad.entries.push_back({static_cast<WordId>(v->num_words()), 1.0});
  EXPECT_THROW(db.Add(bad, FeatureVector{}), InvalidArgumentError);
}

}  // namespace
}  // namespace loopdetect
