// The fixed objects the database and checkpoint targets load against, shared with
// make_corpus.cc, which writes their seed files: the corpus only parses with this vocabulary.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "loopdetect/features.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/place_index_options.h"
#include "loopdetect/vocabulary.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect::fuzz {

// k = 3, L = 3: 40 nodes, 27 words.
inline std::shared_ptr<const Vocabulary> FuzzVocabulary() {
  static const auto v = std::make_shared<const Vocabulary>(internal::MakeSyntheticVocabulary(3, 3, 7));
  return v;
}

// The checkpoint target's indexes: 0 the vocabulary tree of FuzzVocabulary, 1 hashbow, 2 hbst
// with small leaves (so that six frames split some).
inline std::unique_ptr<PlaceIndex> FuzzIndex(int which) {
  PlaceIndexOptions o;
  o.method = which == 0 ? IndexMethod::kVocabularyTree : which == 1 ? IndexMethod::kHashBow : IndexMethod::kHbst;
  o.hashbow.bits = 8;
  o.hbst.max_leaf_size = 8;
  return MakePlaceIndex(o, FuzzVocabulary(), 1);
}
constexpr int kFuzzIndexes = 3;

inline LoopDetectorOptions FuzzDetectorOptions() {
  LoopDetectorOptions o;
  o.direct_index_levels_up = 1;
  o.dislocal_frames = 2;
  o.k = 1;
  o.alpha = 0.05;
  o.verification.min_inliers = 8;
  return o;
}

inline CameraIntrinsics FuzzIntrinsics() {
  CameraIntrinsics k;
  k.fx = k.fy = 100.0;
  k.cx = 80.0;
  k.cy = 60.0;
  return k;
}

// Frame `place` of a small synthetic world: 16 features near the vocabulary's words at fixed
// positions, so that frames of the same place match, verify and close loops.
inline Features FuzzFeatures(int place, int variant) {
  const Vocabulary& v = *FuzzVocabulary();
  Features f;
  f.image_width = 160;
  f.image_height = 120;
  for (int i = 0; i < 16; ++i) {
    const auto word = static_cast<WordId>((place * 11 + i * 5) % static_cast<int>(v.num_words()));
    Descriptor256 d = v.node_descriptor(v.node_of_word(word));
    d.words[static_cast<std::size_t>(i % 4)] ^= std::uint64_t{1} << ((i * 13 + place) % 64);
    if (variant) d.words[static_cast<std::size_t>((i + 1) % 4)] ^= std::uint64_t{1} << ((i * 7 + variant) % 64);
    Keypoint k;
    k.x = static_cast<float>(10 + (i * 37 + place * 17) % 140) + 0.25f * static_cast<float>(variant);
    k.y = static_cast<float>(8 + (i * 23 + place * 29) % 100);
    k.size = 31.f;
    k.response = 1.f;
    f.keypoints.push_back(k);
    f.descriptors.push_back(d);
  }
  return f;
}

}  // namespace loopdetect::fuzz
