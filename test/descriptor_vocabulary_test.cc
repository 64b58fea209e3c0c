// DescriptorVocabulary: float k-means deterministic for a seed, words found against brute force,
// DBoW2's k-majority centre on hand-made rows, TF-IDF by hand, kinds refused with both named,
// the file format's checks; DescriptorDatabase ranks like brute-force scoring.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "loopdetect/core/random.h"
#include "loopdetect/descriptor_vocabulary.h"
#include "loopdetect/errors.h"
#include "test/fixture_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

// `images` sets of `per_image` float rows of dimension `dim`, around `blobs` centres far apart
// (blob b: coordinate b % dim = 10 (b / dim + 1), noise +-0.5); row i of an image is in blob i % blobs.
std::vector<DescriptorSet> FloatBlobs(int images, int per_image, int dim, int blobs, std::uint64_t seed) {
  internal::Random random(seed);
  std::vector<DescriptorSet> out(static_cast<std::size_t>(images));
  for (DescriptorSet& s : out) {
    s.kind = DescriptorKind::kSift;
    s.width = dim;
    for (int i = 0; i < per_image; ++i) {
      const int b = i % blobs;
      for (int d = 0; d < dim; ++d) s.floats.push_back(static_cast<float>((d == b % dim ? 10.0 * (b / dim + 1) : 0.0) + random.Uniform() - 0.5));
      s.keypoints.push_back(Keypoint());
    }
  }
  return out;
}

DescriptorSet RandomBinary(DescriptorKind kind, int width, int rows, std::uint64_t seed) {
  internal::Random random(seed);
  DescriptorSet s;
  s.kind = kind;
  s.width = width;
  for (int i = 0; i < rows; ++i) {
    for (int b = 0; b < s.row_bytes(); ++b) {
      std::uint8_t v = static_cast<std::uint8_t>(random.Next());
      if (b == s.row_bytes() - 1 && width % 8) v &= static_cast<std::uint8_t>((1u << (width % 8)) - 1);
      s.bytes.push_back(v);
    }
    s.keypoints.push_back(Keypoint());
  }
  return s;
}

TEST(DescriptorVocabulary, FloatKMeansIsDeterministicForASeed) {
  const std::vector<DescriptorSet> images = FloatBlobs(6, 200, 16, 40, 7);
  DescriptorVocabularyOptions o;
  o.branching = 5;
  o.levels = 3;
  o.seed = 3;
  const DescriptorVocabulary a = DescriptorVocabulary::Train(images, o);
  const DescriptorVocabulary b = DescriptorVocabulary::Train(images, o);
  ASSERT_EQ(a.num_nodes(), b.num_nodes());
  ASSERT_EQ(a.num_words(), b.num_words());
  for (NodeId n = 1; n < a.num_nodes(); ++n)
    for (int d = 0; d < 16; ++d) ASSERT_EQ(a.float_centre(n)[d], b.float_centre(n)[d]) << n;
  for (const DescriptorSet& s : images)
    for (std::size_t i = 0; i < s.size(); ++i) ASSERT_EQ(a.Quantize(s.float_row(i)), b.Quantize(s.float_row(i)));
}

TEST(DescriptorVocabulary, WellSeparatedBlobsEachBecomeOneWord) {
  // 4 blobs, k = 4, one level: k-means++ seeds one centre per blob (D^2 sampling of blobs 100x
  // apart), so every blob is one word and no two blobs share one.
  const std::vector<DescriptorSet> images = FloatBlobs(5, 40, 8, 4, 11);
  DescriptorVocabularyOptions o;
  o.branching = 4;
  o.levels = 1;
  const DescriptorVocabulary v = DescriptorVocabulary::Train(images, o);
  ASSERT_EQ(v.num_words(), 4u);
  std::vector<WordId> word_of_blob(4, std::numeric_limits<WordId>::max());
  for (const DescriptorSet& s : images)
    for (std::size_t i = 0; i < s.size(); ++i) {
      const WordId w = v.Quantize(s.float_row(i));
      if (word_of_blob[i % 4] == std::numeric_limits<WordId>::max()) word_of_blob[i % 4] = w;
      EXPECT_EQ(w, word_of_blob[i % 4]) << i;
    }
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) EXPECT_NE(word_of_blob[a], word_of_blob[b]);
}

TEST(DescriptorVocabulary, ARowLandsInTheWordOfItsNearestCentreByBruteForce) {
  for (bool binary : {false, true}) {
    std::vector<DescriptorSet> images;
    if (binary) {
      for (int i = 0; i < 4; ++i) images.push_back(RandomBinary(DescriptorKind::kBrisk, 512, 100, 20 + i));
    } else {
      images = FloatBlobs(4, 100, 12, 30, 5);
    }
    DescriptorVocabularyOptions o;
    o.branching = 9;
    o.levels = 1;  // one level: the words are the root's children, greedy descent = nearest word
    const DescriptorVocabulary v = DescriptorVocabulary::Train(images, o);
    ASSERT_EQ(v.num_words(), 9u);
    const std::vector<DescriptorSet> probes = binary ? std::vector<DescriptorSet>{RandomBinary(DescriptorKind::kBrisk, 512, 200, 99)} : FloatBlobs(1, 200, 12, 30, 99);
    for (std::size_t i = 0; i < probes[0].size(); ++i) {
      double best = std::numeric_limits<double>::infinity();
      std::vector<WordId> nearest;  // all words at the minimum distance
      for (NodeId n = 1; n < v.num_nodes(); ++n) {
        double d = 0.0;
        if (binary) {
          for (int b = 0; b < 512; ++b) d += ((probes[0].binary_row(i)[b / 8] ^ v.binary_centre(n)[b / 8]) >> (b % 8)) & 1;
        } else {
          for (int c = 0; c < 12; ++c) d += std::pow(double{probes[0].float_row(i)[c]} - v.float_centre(n)[c], 2);
        }
        if (d < best - 1e-9) {
          best = d;
          nearest.clear();
        }
        if (std::abs(d - best) <= 1e-9) nearest.push_back(n - 1);  // leaves are nodes 1..9, words 0..8 in order
      }
      const WordId w = binary ? v.Quantize(probes[0].binary_row(i)) : v.Quantize(probes[0].float_row(i));
      EXPECT_NE(std::find(nearest.begin(), nearest.end(), w), nearest.end()) << (binary ? "binary " : "float ") << i;
    }
  }
}

// `blobs` centres 1000 apart (blob b: coordinate b = 1000), `per_blob` rows each with noise
// +-0.5, shuffled into one set: separated so far that k-means++ seeds one centre per blob.
DescriptorSet FarBlobs(int blobs, int per_blob, int dim, std::uint64_t seed) {
  internal::Random random(seed);
  DescriptorSet s;
  s.kind = DescriptorKind::kLearned;
  s.width = dim;
  for (int i = 0; i < blobs * per_blob; ++i) {
    const int b = static_cast<int>(random.Below(static_cast<std::uint64_t>(blobs)));
    for (int d = 0; d < dim; ++d) s.floats.push_back(static_cast<float>((d == b ? 1000.0 : 0.0) + random.Uniform() - 0.5));
    s.keypoints.push_back(Keypoint());
  }
  return s;
}

// Index of the blob row i of FarBlobs was drawn from: its largest coordinate.
int BlobOf(const DescriptorSet& s, std::size_t i) {
  const float* row = s.float_row(i);
  return static_cast<int>(std::max_element(row, row + s.width) - row);
}

// Sum over rows of the squared L2 distance to the centre of the row's word (one level: the
// words' centres are nodes 1..k).
double Energy(const DescriptorVocabulary& v, const DescriptorSet& s) {
  double e = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const WordId w = v.Quantize(s.float_row(i));
    for (int d = 0; d < s.width; ++d) e += std::pow(double{s.float_row(i)[d]} - v.float_centre(static_cast<NodeId>(w + 1))[d], 2);
  }
  return e;
}

TEST(DescriptorVocabularyMiniBatch, AFlatVocabularyMakesEachFarBlobOneWord) {
  const DescriptorSet rows = FarBlobs(24, 60, 32, 4);
  DescriptorVocabularyOptions o;
  o.branching = 24;
  o.levels = 1;
  o.mini_batch_size = 128;
  o.mini_batch_iterations = 20;
  const DescriptorVocabulary v = DescriptorVocabulary::Train({rows}, o);
  ASSERT_EQ(v.num_words(), 24u);
  std::vector<WordId> word_of_blob(24, std::numeric_limits<WordId>::max());
  std::vector<int> blob_of_word(24, -1);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const int b = BlobOf(rows, i);
    const WordId w = v.Quantize(rows.float_row(i));
    if (word_of_blob[b] == std::numeric_limits<WordId>::max()) word_of_blob[b] = w;
    if (blob_of_word[w] < 0) blob_of_word[w] = b;
    EXPECT_EQ(w, word_of_blob[b]) << i;   // a blob is one word
    EXPECT_EQ(blob_of_word[w], b) << i;   // and a word one blob
  }
}

TEST(DescriptorVocabularyMiniBatch, ComesWithinTenPercentOfLloydsEnergyOnUnclusteredData) {
  // Uniform rows: no true clusters, so the energy shows how well the centres settle.
  internal::Random random(8);
  DescriptorSet rows;
  rows.kind = DescriptorKind::kLearned;
  rows.width = 8;
  for (int i = 0; i < 6000; ++i) {
    for (int d = 0; d < 8; ++d) rows.floats.push_back(static_cast<float>(random.Uniform()));
    rows.keypoints.push_back(Keypoint());
  }
  DescriptorVocabularyOptions lloyd;
  lloyd.branching = 16;
  lloyd.levels = 1;
  lloyd.max_iterations = 30;
  DescriptorVocabularyOptions mini = lloyd;
  mini.mini_batch_size = 256;
  mini.mini_batch_iterations = 60;
  const double e_lloyd = Energy(DescriptorVocabulary::Train({rows}, lloyd), rows);
  const double e_mini = Energy(DescriptorVocabulary::Train({rows}, mini), rows);
  EXPECT_LT(e_mini, 1.10 * e_lloyd) << e_mini << " vs " << e_lloyd;
  // And far better than the k-means++ seeds alone would be: one iteration of one batch.
  DescriptorVocabularyOptions barely = mini;
  barely.mini_batch_size = 48;
  barely.mini_batch_iterations = 1;
  EXPECT_GT(Energy(DescriptorVocabulary::Train({rows}, barely), rows), e_mini);
}

TEST(DescriptorVocabularyMiniBatch, BinaryRowsUseBitFrequenciesAndFindTheirBlobs) {
  // 8 random 512-bit centres; each row is one of them with 5 % of its bits flipped.
  const int blobs = 8, width = 512;
  const DescriptorSet centres = RandomBinary(DescriptorKind::kBrisk, width, blobs, 31);
  internal::Random random(32);
  DescriptorSet rows;
  rows.kind = DescriptorKind::kBrisk;
  rows.width = width;
  std::vector<int> blob;
  for (int i = 0; i < 1200; ++i) {
    const int b = static_cast<int>(random.Below(blobs));
    blob.push_back(b);
    std::vector<std::uint8_t> row(centres.binary_row(static_cast<std::size_t>(b)), centres.binary_row(static_cast<std::size_t>(b)) + width / 8);
    for (int bit = 0; bit < width; ++bit)
      if (random.Uniform() < 0.05) row[static_cast<std::size_t>(bit / 8)] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    rows.bytes.insert(rows.bytes.end(), row.begin(), row.end());
    rows.keypoints.push_back(Keypoint());
  }
  DescriptorVocabularyOptions o;
  o.branching = blobs;
  o.levels = 1;
  o.mini_batch_size = 64;
  o.mini_batch_iterations = 10;
  const DescriptorVocabulary v = DescriptorVocabulary::Train({rows}, o);
  ASSERT_EQ(v.num_words(), static_cast<std::size_t>(blobs));
  std::vector<WordId> word_of_blob(blobs, std::numeric_limits<WordId>::max());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const WordId w = v.Quantize(rows.binary_row(i));
    if (word_of_blob[static_cast<std::size_t>(blob[i])] == std::numeric_limits<WordId>::max()) word_of_blob[static_cast<std::size_t>(blob[i])] = w;
    EXPECT_EQ(w, word_of_blob[static_cast<std::size_t>(blob[i])]) << i;
  }
  // Each word's centre is its blob's true centre: the majority of 5 %-noisy copies.
  for (int b = 0; b < blobs; ++b) {
    const std::uint8_t* c = v.binary_centre(static_cast<NodeId>(word_of_blob[static_cast<std::size_t>(b)] + 1));
    EXPECT_EQ(HammingDistance(c, centres.binary_row(static_cast<std::size_t>(b)), width / 8), 0) << b;
  }
}

TEST(DescriptorVocabularyMiniBatch, IsDeterministicForASeedAndChecksItsOptions) {
  const DescriptorSet rows = FarBlobs(6, 100, 8, 9);
  DescriptorVocabularyOptions o;
  o.branching = 4;
  o.levels = 2;
  o.mini_batch_size = 50;
  o.mini_batch_iterations = 5;
  o.seed = 12;
  const DescriptorVocabulary a = DescriptorVocabulary::Train({rows}, o);
  const DescriptorVocabulary b = DescriptorVocabulary::Train({rows}, o);
  ASSERT_EQ(a.num_nodes(), b.num_nodes());
  for (NodeId n = 1; n < a.num_nodes(); ++n)
    for (int d = 0; d < 8; ++d) ASSERT_EQ(a.float_centre(n)[d], b.float_centre(n)[d]) << n;
  o.mini_batch_size = -1;
  EXPECT_THROW(o.Check(), InvalidArgumentError);
  o.mini_batch_size = 10;
  o.mini_batch_iterations = 0;
  try {
    o.Check();
    FAIL() << "expected InvalidArgumentError";
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("mini_batch_iterations must be >= 1"), std::string::npos) << e.what();
  }
}

TEST(KMajorityCentre, SetsABitWhenAtLeastHalfTheRowsHaveIt) {
  // Width 12 (2 bytes). Rows (bits 0..11, byte 0 holds bits 0..7):
  const std::uint8_t r0[2] = {0b00000111, 0b0001};
  const std::uint8_t r1[2] = {0b00000011, 0b0011};
  const std::uint8_t r2[2] = {0b00000001, 0b0110};
  // 3 rows: bit set where >= 2 rows have it: bit 0 (3), bit 1 (2), bit 2 (1: no); bit 8 (2), bit 9 (2), bit 10 (1: no).
  EXPECT_EQ(KMajorityCentre({r0, r1, r2}, 12), (std::vector<std::uint8_t>{0b00000011, 0b0011}));
  // 4 rows: ties (2 of 4) are set, as DBoW2: bit 0 (4), 1 (3), 2 (2: set), 7 (1: no); 8 (3), 9 (3), 10 (1).
  const std::uint8_t r3[2] = {0b10000111, 0b0011};
  EXPECT_EQ(KMajorityCentre({r0, r1, r2, r3}, 12), (std::vector<std::uint8_t>{0b00000111, 0b0011}));
  // One row: itself.
  EXPECT_EQ(KMajorityCentre({r2}, 12), (std::vector<std::uint8_t>{0b00000001, 0b0110}));
}

TEST(DescriptorVocabulary, TfIdfWeightsAreLogOfImagesOverImagesWithTheWord) {
  // Two well-separated blobs, 3 images: images 0, 1 have rows of both blobs, image 2 of blob 0
  // only. Word of blob 0: idf log(3/3) = 0 (dropped); word of blob 1: log(3/2).
  std::vector<DescriptorSet> images = FloatBlobs(2, 10, 4, 2, 1);
  images.push_back(FloatBlobs(1, 1, 4, 2, 2)[0]);  // one row, blob 0
  DescriptorVocabularyOptions o;
  o.branching = 2;
  o.levels = 1;
  const DescriptorVocabulary v = DescriptorVocabulary::Train(images, o);
  ASSERT_EQ(v.num_words(), 2u);
  const WordId w0 = v.Quantize(images[0].float_row(0)), w1 = v.Quantize(images[0].float_row(1));
  ASSERT_NE(w0, w1);
  EXPECT_NEAR(v.idf(w0), 0.0, 1e-12);
  EXPECT_NEAR(v.idf(w1), std::log(1.5), 1e-12);
  const BowVector bow = v.Transform(images[0]);  // L1 scoring: normalised to sum 1
  ASSERT_EQ(bow.size(), 1u);
  EXPECT_EQ(bow.entries[0].word, w1);
  EXPECT_DOUBLE_EQ(bow.entries[0].weight, 1.0);
}

TEST(DescriptorVocabulary, RefusesDescriptorsOfAnotherKindNamingBoth) {
  DescriptorVocabularyOptions o;
  o.branching = 4;
  o.levels = 2;
  const DescriptorVocabulary sift = DescriptorVocabulary::Train(FloatBlobs(3, 50, 128, 8, 4), o);
  const DescriptorVocabulary brisk = DescriptorVocabulary::Train({RandomBinary(DescriptorKind::kBrisk, 512, 80, 1)}, o);
  try {
    sift.Transform(RandomBinary(DescriptorKind::kBrisk, 512, 5, 2));
    FAIL();
  } catch (const InvalidArgumentError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("sift (128 float)"), std::string::npos) << m;
    EXPECT_NE(m.find("brisk (512-bit binary)"), std::string::npos) << m;
  }
  try {
    brisk.Transform(RandomBinary(DescriptorKind::kAkaze, 486, 5, 2));
    FAIL();
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("akaze (486-bit binary)"), std::string::npos) << e.what();
  }
  // Training on a mix is refused the same way.
  EXPECT_THROW(DescriptorVocabulary::Train({RandomBinary(DescriptorKind::kBrisk, 512, 20, 1), FloatBlobs(1, 20, 128, 4, 1)[0]}, o),
               InvalidArgumentError);
}

TEST(DescriptorVocabulary, FileRoundTripsRecordsTheKindAndRejectsCorruption) {
  test::TempDir dir;
  DescriptorVocabularyOptions o;
  o.branching = 6;
  o.levels = 2;
  const DescriptorSet rows = RandomBinary(DescriptorKind::kAkaze, 486, 300, 8);
  const DescriptorVocabulary v = DescriptorVocabulary::Train({rows}, o);
  v.Save(dir.file("v.ldkv"));
  const DescriptorVocabulary w = DescriptorVocabulary::Load(dir.file("v.ldkv"));
  EXPECT_EQ(w.kind(), DescriptorKind::kAkaze);
  EXPECT_EQ(w.width(), 486);
  EXPECT_EQ(w.num_words(), v.num_words());
  EXPECT_EQ(w.Transform(rows), v.Transform(rows));
  std::string bytes = test::ReadText(dir.file("v.ldkv"));
  bytes[bytes.size() / 2] ^= 0x40;
  std::ofstream(dir.file("bad.ldkv"), std::ios::binary) << bytes;
  try {
    DescriptorVocabulary::Load(dir.file("bad.ldkv"));
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.ldkv"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
  std::ofstream(dir.file("other.bin"), std::ios::binary) << "NOTAVOCABULARY...";
  EXPECT_THROW(DescriptorVocabulary::Load(dir.file("other.bin")), FormatError);
}

TEST(DescriptorDatabase, RanksFramesAsBruteForceScoringDoes) {
  std::vector<DescriptorSet> images;  // different sizes: different blob mixtures
  for (int i = 0; i < 8; ++i) images.push_back(FloatBlobs(1, 5 + 7 * i, 10, 25, static_cast<std::uint64_t>(i))[0]);
  DescriptorVocabularyOptions o;
  o.branching = 5;
  o.levels = 2;
  const DescriptorVocabulary v = DescriptorVocabulary::Train(images, o);
  DescriptorDatabase db(v.scoring());
  std::vector<BowVector> bows;
  for (const DescriptorSet& s : images) {
    bows.push_back(v.Transform(s));
    db.Add(bows.back());
  }
  const std::vector<DescriptorSet> probe = FloatBlobs(1, 30, 10, 25, 77);
  const BowVector q = v.Transform(probe[0]);
  const std::vector<QueryResult> r = db.Query(q, 8, 5);  // frames 0..5 only
  std::vector<QueryResult> brute;
  for (FrameId f = 0; f <= 5; ++f) {
    const double s = Score(v.scoring(), q, bows[f]);
    if (s > 0.0) brute.push_back({f, s});
  }
  std::stable_sort(brute.begin(), brute.end(), [](const QueryResult& a, const QueryResult& b) { return a.score > b.score; });
  ASSERT_EQ(r.size(), brute.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i].frame, brute[i].frame);
    EXPECT_DOUBLE_EQ(r[i].score, brute[i].score);
  }
  EXPECT_NEAR(db.Query(bows[3], 1, 7).at(0).score, 1.0, 1e-9);  // a frame's own vector scores 1
}

}  // namespace
}  // namespace loopdetect
