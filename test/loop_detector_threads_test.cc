// LoopDetector's thread-safety contract under load (run under ThreadSanitizer by
// tools/sanitize.sh): one thread processes frames and saves checkpoints while two others read
// num_frames(), result(), loops() and stats() as fast as they can.
#include <atomic>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

#include "loopdetect/loop_detector.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "test/test_util.h"
#include "tools/synthetic_drive.h"

namespace loopdetect {
namespace {

TEST(LoopDetectorThreads, TwoReadersSeeConsistentResultsWhileOneThreadAddsFramesAndSaves) {
  const auto vocabulary = std::make_shared<const Vocabulary>(internal::MakeSyntheticVocabulary(10, 3, 1));
  cli::SyntheticDriveOptions o;
  o.features_per_frame = 80;
  o.landmarks_per_frame = 8;
  o.revisit_every = 120;
  o.revisit_length = 30;
  o.min_revisit_age = 40;
  const cli::SyntheticDrive drive(*vocabulary, o);
  LoopDetectorOptions options;
  options.direct_index_levels_up = 1;
  LoopDetector detector(vocabulary, options);
  test::TempDir dir;

  std::atomic<bool> done{false};
  std::atomic<long> reads{0};
  std::atomic<int> problems{0};
  auto reader = [&] {
    std::size_t last_frames = 0, last_loops = 0;
    while (!done.load()) {
      const std::size_t n = detector.num_frames();
      if (n < last_frames) ++problems;
      if (n > 0) {
        const DetectionResult r = detector.result(static_cast<FrameId>(n - 1));
        if (r.query != n - 1) ++problems;
        if (r.status == DetectionStatus::kLoop && (r.match < 0 || r.match >= static_cast<std::int64_t>(r.query))) ++problems;
      }
      const std::vector<DetectionResult> loops = detector.loops();
      if (loops.size() < last_loops) ++problems;
      for (const DetectionResult& r : loops)
        if (r.status != DetectionStatus::kLoop || r.match < 0 || static_cast<int>(r.verification.inliers.size()) != r.verification.num_inliers)
          ++problems;
      const DetectorStats s = detector.stats();  // read last: never behind what was read before
      if (s.frames < n || s.loops < loops.size() || s.loops > s.frames) ++problems;
      last_frames = n;
      last_loops = loops.size();
      ++reads;
    }
  };
  std::thread first(reader), second(reader);
  const std::size_t frames = 600;
  for (std::size_t i = 0; i < frames; ++i) {
    detector.Process(drive.Frame(i), drive.Timestamp(i));
    if ((i + 1) % 150 == 0) detector.Save(dir.file("state.ldck"));  // checkpoints while readers read
  }
  done = true;
  first.join();
  second.join();
  EXPECT_EQ(problems.load(), 0);
  EXPECT_GT(reads.load(), 20);
  const DetectorStats s = detector.stats();
  EXPECT_EQ(s.frames, frames);
  EXPECT_GT(s.loops, 10u);  // the revisits close loops: the readers saw verification results
  EXPECT_EQ(s.postings, detector.index().num_entries());
  EXPECT_EQ(LoopDetector::Load(dir.file("state.ldck"), vocabulary, options).num_frames(), frames);
}

}  // namespace
}  // namespace loopdetect
