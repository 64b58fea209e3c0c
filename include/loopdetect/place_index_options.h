// Which place index a detector uses, with every method's options (the `index:` section of the
// configuration), and the factory that makes one.
#pragma once

#include <memory>

#include "loopdetect/hashbow_index.h"
#include "loopdetect/hbst_index.h"
#include "loopdetect/place_index.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect {

struct PlaceIndexOptions {
  // vocabulary_tree needs a trained vocabulary; hashbow (random bits) and hbst need nothing but
  // the frames (no training pass).
  IndexMethod method = IndexMethod::kVocabularyTree;
  HashBowOptions hashbow;  // index.hashbow.*
  HbstOptions hbst;        // index.hbst.*

  // Throws InvalidArgumentError listing every out-of-range field of every method's options.
  void Check() const;
};

// A new, empty index of options.method. The vocabulary tree is made on `vocabulary` with the direct
// index `direct_index_levels_up` levels above the words (InvalidArgumentError without a vocabulary);
// the other methods ignore both.
std::unique_ptr<PlaceIndex> MakePlaceIndex(const PlaceIndexOptions& options, std::shared_ptr<const Vocabulary> vocabulary,
                                           int direct_index_levels_up);

}  // namespace loopdetect
