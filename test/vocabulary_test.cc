#include "loopdetect/vocabulary.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "loopdetect/core/file_util.h"
#include "loopdetect/errors.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using test::ClusteredImages;

VocabularyTrainOptions SmallOptions(int threads = 1) {
  VocabularyTrainOptions o;
  o.branching = 4;
  o.levels = 3;
  o.seed = 42;
  o.num_threads = threads;
  return o;
}

TEST(VocabularyTraining, SameInputAndSeedGiveByteIdenticalFiles) {
  const auto images = ClusteredImages(20, 100, 40, 1);
  test::TempDir dir;
  Vocabulary::Train(images, SmallOptions()).Save(dir.file("a.ldv"));
  Vocabulary::Train(images, SmallOptions()).Save(dir.file("b.ldv"));
  EXPECT_EQ(internal::ReadFile(dir.file("a.ldv")), internal::ReadFile(dir.file("b.ldv")));
}

TEST(VocabularyTraining, ResultDoesNotDependOnTheThreadCount) {
  const auto images = ClusteredImages(30, 200, 60, 2);
  const Vocabulary one = Vocabulary::Train(images, SmallOptions(1));
  const Vocabulary two = Vocabulary::Train(images, SmallOptions(2));
  const Vocabulary three = Vocabulary::Train(images, SmallOptions(3));
  EXPECT_TRUE(one == two);
  EXPECT_TRUE(one == three);
  EXPECT_EQ(one.checksum(), two.checksum());
}

TEST(VocabularyTraining, DifferentSeedsGiveDifferentTrees) {
  const auto images = ClusteredImages(20, 100, 40, 3);
  VocabularyTrainOptions other = SmallOptions();
  other.seed = 7;
  EXPECT_FALSE(Vocabulary::Train(images, SmallOptions()) == Vocabulary::Train(images, other));
}

TEST(VocabularyTraining, TreeRespectsBranchingAndDepth) {
  const auto images = ClusteredImages(20, 150, 200, 4);
  const Vocabulary v = Vocabulary::Train(images, SmallOptions());
  EXPECT_EQ(v.branching(), 4);
  EXPECT_EQ(v.levels(), 3);
  EXPECT_LE(v.num_words(), 64u);
  EXPECT_GT(v.num_words(), 16u);
  for (NodeId n = 0; n < v.num_nodes(); ++n) {
    EXPECT_LE(v.num_children(n), 4);
    EXPECT_LE(v.depth(n), 3);
    if (v.is_leaf(n)) {
      EXPECT_EQ(v.node_of_word(v.word_of_node(n)), n);
    }
    for (int c = 0; c < v.num_children(n); ++c) EXPECT_EQ(v.parent(v.first_child(n) + c), n);
  }
}

TEST(VocabularyTraining, TrainingDescriptorLandsInLeafWhoseCentroidIsNearestAmongSiblings) {
  const auto images = ClusteredImages(10, 100, 30, 5);
  const Vocabulary v = Vocabulary::Train(images, SmallOptions());
  for (const auto& image : images) {
    for (const Descriptor256& d : image) {
      const NodeId leaf = v.node_of_word(v.TransformOne(d));
      const NodeId parent = v.parent(leaf);
      const int own = HammingDistance(d, v.node_descriptor(leaf));
      for (int c = 0; c < v.num_children(parent); ++c)
        ASSERT_LE(own, HammingDistance(d, v.node_descriptor(v.first_child(parent) + c)));
    }
  }
}

TEST(VocabularyTraining, CentroidsAreBitwiseMajorityOfTheirDescriptorsWhenConverged) {
  // Two well separated groups of identical-but-for-one-bit descriptors: k=2, L=1 must find them.
  Descriptor256 zero, ones;
  ones.words = {~0ull, ~0ull, ~0ull, ~0ull};
  std::vector<std::vector<Descriptor256>> images(1);
  for (int i = 0; i < 5; ++i) {
    Descriptor256 a = zero, b = ones;
    a.SetBit(i);
    b.words[0] &= ~(std::uint64_t{1} << i);
    images[0].push_back(a);
    images[0].push_back(b);
  }
  VocabularyTrainOptions o;
  o.branching = 2;
  o.levels = 1;
  const Vocabulary v = Vocabulary::Train(images, o);
  ASSERT_EQ(v.num_words(), 2u);
  std::set<Descriptor256> centres = {v.node_descriptor(1), v.node_descriptor(2)};
  EXPECT_TRUE(centres.count(zero));  // each bit is set in 1 of 5 -> majority 0
  EXPECT_TRUE(centres.count(ones));
}

TEST(VocabularyTraining, IdfWeightsAreLogOfImagesOverImagesContainingTheWord) {
  const auto images = ClusteredImages(12, 50, 20, 6);
  const Vocabulary v = Vocabulary::Train(images, SmallOptions());
  std::vector<int> images_with(v.num_words(), 0);
  for (const auto& image : images) {
    std::set<WordId> words;
    for (const auto& d : image) words.insert(v.TransformOne(d));
    for (WordId w : words) ++images_with[w];
  }
  for (WordId w = 0; w < v.num_words(); ++w)
    EXPECT_NEAR(v.word_weight(w), std::log(12.0 / std::max(1, images_with[w])), 1e-12);
}

TEST(VocabularyTraining, TinyInputWithFewerDescriptorsThanBranchesStillGivesWords) {
  internal::Random rng(9);
  std::vector<std::vector<Descriptor256>> images = {{test::RandomDescriptor(rng), test::RandomDescriptor(rng)}};
  const Vocabulary v = Vocabulary::Train(images, SmallOptions());
  EXPECT_EQ(v.num_words(), 2u);
}

TEST(VocabularyTraining, InvalidOptionsAndEmptyInputAreRejected) {
  VocabularyTrainOptions o;
  o.branching = 1;
  o.levels = 0;
  try {
    o.Check();
    FAIL() << "expected InvalidArgumentError";
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("branching"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("levels"), std::string::npos);  // all errors at once
  }
  EXPECT_THROW(Vocabulary::Train({}, SmallOptions()), InvalidArgumentError);
}

class VocabularyTransformTest : public ::testing::Test {
 protected:
  void SetUp() override {
    images_ = ClusteredImages(20, 120, 50, 11);
    vocabulary_ = Vocabulary::Train(images_, SmallOptions());
  }
  std::vector<std::vector<Descriptor256>> images_;
  Vocabulary vocabulary_;
};

TEST_F(VocabularyTransformTest, BowVectorIsSortedUniqueAndL1Normalised) {
  const BowVector bow = vocabulary_.Transform(images_[0]);
  ASSERT_FALSE(bow.empty());
  double sum = 0.0;
  for (std::size_t i = 0; i < bow.size(); ++i) {
    if (i > 0) {
      EXPECT_LT(bow.entries[i - 1].word, bow.entries[i].word);
    }
    sum += bow.entries[i].weight;
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_NEAR(vocabulary_.Score(bow, bow), 1.0, 1e-12);
}

TEST_F(VocabularyTransformTest, TfIdfWeightIsOccurrencesTimesIdfBeforeNormalisation) {
  // Two descriptors of distinct, informative (weight > 0) words; the first occurs twice.
  std::vector<Descriptor256> picked;
  std::vector<WordId> words;
  for (const auto& image : images_) {
    for (const Descriptor256& d : image) {
      const WordId w = vocabulary_.TransformOne(d);
      if (vocabulary_.word_weight(w) > 0 && (words.empty() || words[0] != w) && words.size() < 2) {
        picked.push_back(d);
        words.push_back(w);
      }
    }
  }
  ASSERT_EQ(words.size(), 2u);
  const std::vector<Descriptor256> d = {picked[0], picked[0], picked[1]};
  const WordId w0 = words[0], w1 = words[1];
  const BowVector bow = vocabulary_.Transform(d);
  const double a = 2 * vocabulary_.word_weight(w0), b = vocabulary_.word_weight(w1);
  EXPECT_NEAR(bow.WeightOf(w0), a / (a + b), 1e-12);
  EXPECT_NEAR(bow.WeightOf(w1), b / (a + b), 1e-12);
}

TEST_F(VocabularyTransformTest, DirectIndexHoldsEveryWeightedFeatureAtTheRequestedLevel) {
  BowVector bow;
  FeatureVector fv;
  vocabulary_.Transform(images_[1], 1, &bow, &fv);
  std::size_t total = 0;
  for (std::size_t i = 0; i < fv.num_nodes(); ++i) {
    if (i > 0) {
      EXPECT_LT(fv.nodes[i - 1], fv.nodes[i]);
    }
    EXPECT_LE(vocabulary_.depth(fv.nodes[i]), 2);
    for (const std::uint32_t* f = fv.begin_of(i); f != fv.end_of(i); ++f) {
      NodeId node = 0;
      vocabulary_.TransformOne(images_[1][*f], 1, &node);
      EXPECT_EQ(node, fv.nodes[i]);
    }
    total += fv.count_of(i);
  }
  std::size_t weighted = 0;
  for (const auto& d : images_[1]) weighted += vocabulary_.word_weight(vocabulary_.TransformOne(d)) > 0;
  EXPECT_EQ(total, weighted);
}

TEST_F(VocabularyTransformTest, BinarySaveLoadRoundTripGivesIdenticalTransforms) {
  test::TempDir dir;
  vocabulary_.Save(dir.file("v.ldv"));
  const Vocabulary loaded = Vocabulary::Load(dir.file("v.ldv"));
  EXPECT_TRUE(loaded == vocabulary_);
  EXPECT_EQ(loaded.checksum(), vocabulary_.checksum());
  for (const auto& image : images_) {
    BowVector a, b;
    FeatureVector fa, fb;
    vocabulary_.Transform(image, 2, &a, &fa);
    loaded.Transform(image, 2, &b, &fb);
    EXPECT_EQ(a, b);
    EXPECT_EQ(fa, fb);
  }
}

}  // namespace
}  // namespace loopdetect
