// The shipped demo sequence (data/kitti_demo: 413 frames rendered along KITTI 00, 61 frames with a
// true loop), its features extracted once per test binary, and a k=10, L=5 vocabulary trained on
// every 3rd frame.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "loopdetect/dataset.h"
#include "loopdetect/features.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect::test {

struct DemoSequence {
  Dataset dataset;
  std::vector<Features> features;
  std::shared_ptr<const Vocabulary> vocabulary;
};

inline const DemoSequence& Demo() {
  static const DemoSequence demo = [] {
    DatasetOptions o;
    o.type = DatasetType::kKitti;
    o.root = std::string(LOOPDETECT_SOURCE_DIR) + "/data/kitti_demo";
    o.sequence = "00";
    DemoSequence d{Dataset::Open(o), {}, nullptr};
    const FeatureExtractor extractor;
    std::vector<std::vector<Descriptor256>> training;
    for (std::size_t i = 0; i < d.dataset.size(); ++i) {
      d.features.push_back(extractor.Extract(d.dataset.LoadImage(i)));
      if (i % 3 == 0) training.push_back(d.features.back().descriptors);
    }
    VocabularyTrainOptions vo;
    vo.branching = 10;
    vo.levels = 5;
    d.vocabulary = std::make_shared<Vocabulary>(Vocabulary::Train(training, vo));
    return d;
  }();
  return demo;
}

}  // namespace loopdetect::test
