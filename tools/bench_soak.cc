// loopdetect bench soak: pushes a synthetic drive (tools/synthetic_drive.h: landmark features
// along a route that revisits earlier stretches, so that there are loops) through
// LoopDetector::Process and reports, every --report-every frames, the resident memory, its
// growth per frame and per database posting, and the per-frame query time; then the query time
// at 5k / 20k / 50k / 100k frames and the bytes per posting overall. At those sizes it also
// times the database query on the drive's bags beside the query as it was before the flat-array
// rewrite (tools/reference_query.h, fed the same bags; the results must be identical), in
// alternating passes over the last 200 frames' bags, and the slowest and the 99th-percentile
// single Add of that database since the previous mark (and overall). Not a test: numbers to read.
#include "tools/bench_soak.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <vector>

#include "loopdetect/core/timing.h"
#include "loopdetect/database.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "tools/add_times.h"
#include "tools/reference_query.h"
#include "tools/synthetic_drive.h"

namespace loopdetect::cli {
namespace {

struct SoakArgs {
  int frames = 50000;
  int features = 200;
  int report_every = 5000;
  int levels = 5;
  int revisit_every = 1000;
  std::uint64_t seed = 1;
  bool compare = true;  // time the database query beside the reference at the marks
};

// Resident set size of this process, bytes (/proc/self/statm).
std::size_t ResidentBytes() {
  std::ifstream statm("/proc/self/statm");
  std::size_t size = 0, resident = 0;
  statm >> size >> resident;
  return resident * static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
}

int RunSoak(const SoakArgs& args) {
  std::cerr << "soak: synthetic k=10, L=" << args.levels << " vocabulary, " << args.frames << " frames of " << args.features
            << " features, a revisit every " << args.revisit_every << " frames\n";
  auto vocabulary = std::make_shared<const Vocabulary>(internal::MakeSyntheticVocabulary(10, args.levels, args.seed));
  SyntheticDriveOptions drive_options;
  drive_options.features_per_frame = args.features;
  drive_options.landmarks_per_frame = std::max(1, args.features / 10);
  drive_options.revisit_every = args.revisit_every;
  drive_options.seed = args.seed;
  const SyntheticDrive drive(*vocabulary, drive_options);
  LoopDetectorOptions options;
  options.direct_index_levels_up = std::min(2, args.levels - 1);
  LoopDetector detector(vocabulary, options);

  const std::size_t rss_start = ResidentBytes();
  std::size_t rss_last = rss_start, postings_last = 0;
  std::vector<double> query_ms, total_ms;  // of the frames since the last report
  std::vector<std::pair<int, double>> marks;  // (frames, median query ms over the 1000 frames before)
  const std::vector<int> mark_frames = {5000, 20000, 50000, 100000};
  // The same bags in a database of their own and in the reference (the detector's index is not
  // reachable from here), for the comparison at the marks.
  Database shadow(vocabulary, options.direct_index_levels_up);
  ReferenceQueryIndex reference(vocabulary->num_words(), vocabulary->scoring());
  std::vector<BowVector> recent_bows;  // last 200 frames
  struct Comparison {
    int frames;
    double ms, reference_ms;
    bool same;
    double max_add_ms, p99_add_ms;  // of the shadow database's adds since the previous mark
    std::size_t max_add_frame;
  };
  AddTimes add_times, all_add_times;
  std::vector<Comparison> comparisons;
  std::vector<double> recent_query;  // last 1000 frames
  // A detection is right when the match shows the query's place: the two views share landmarks
  // (route positions closer than features / landmarks per frame). Revisit frames are those that
  // drive an earlier stretch (each has a true loop); the first frames after a revisit overlap
  // the last ones before it, and find them too.
  std::size_t revisit_frames = 0, revisit_loops = 0, right = 0, wrong = 0;
  std::printf("%8s %11s %9s %14s %14s %10s %10s %7s\n", "frames", "postings", "RSS MiB", "RSS B/frame", "RSS B/posting",
              "query ms", "frame ms", "loops");
  for (int i = 0; i < args.frames; ++i) {
    const auto frame = static_cast<std::size_t>(i);
    const auto start = internal::SteadyClock::now();
    const DetectionResult r = detector.Process(drive.Frame(frame), drive.Timestamp(frame));
    const double ms = internal::MillisecondsSince(start);
    query_ms.push_back(r.times.query_ms);
    total_ms.push_back(ms);
    recent_query.push_back(r.times.query_ms);
    if (recent_query.size() > 1000) recent_query.erase(recent_query.begin());
    if (drive.IsRevisit(frame)) {
      ++revisit_frames;
      revisit_loops += r.status == DetectionStatus::kLoop;
    }
    if (r.status == DetectionStatus::kLoop) {
      const auto a = static_cast<std::int64_t>(drive.Position(frame));
      const auto b = static_cast<std::int64_t>(drive.Position(static_cast<std::size_t>(r.match)));
      ++(std::abs(a - b) < args.features / drive_options.landmarks_per_frame ? right : wrong);
    }
    const int done = i + 1;
    if (args.compare) {
      BowVector bow;
      FeatureVector fv;
      vocabulary->Transform(drive.Frame(frame).descriptors, options.direct_index_levels_up, &bow, &fv);
      const auto add_start = internal::SteadyClock::now();
      shadow.Add(bow, fv);
      const double add_ms = internal::MillisecondsSince(add_start);
      add_times.Record(frame, add_ms);
      all_add_times.Record(frame, add_ms);
      reference.Add(bow);
      recent_bows.push_back(std::move(bow));
      if (recent_bows.size() > 200) recent_bows.erase(recent_bows.begin());
    }
    if (std::find(mark_frames.begin(), mark_frames.end(), done) != mark_frames.end()) {
      marks.emplace_back(done, internal::UpperMedian(recent_query));
      if (args.compare) {
        // The detector's query: all frames but those of its dislocal window (dislocal_s at the
        // drive's 10 frames a second).
        const std::int64_t last = done - 1 - static_cast<std::int64_t>(options.dislocal_s * 10.0);
        std::vector<double> ms, reference_ms;
        bool same = true;
        std::vector<std::vector<QueryResult>> expected(recent_bows.size());
        for (int pass = 0; pass < 4; ++pass) {
          const bool old = pass == 1 || pass == 2;
          for (std::size_t q = 0; q < recent_bows.size(); ++q) {
            const auto start = internal::SteadyClock::now();
            auto results = old ? reference.Query(recent_bows[q], options.max_db_results, last)
                               : shadow.Query(recent_bows[q], options.max_db_results, last);
            (old ? reference_ms : ms).push_back(internal::MillisecondsSince(start));
            if (pass == 0) expected[q] = std::move(results);
            else same = same && results == expected[q];
          }
        }
        comparisons.push_back({done, internal::UpperMedian(ms), internal::UpperMedian(reference_ms), same, add_times.max_ms(),
                               add_times.p99_ms(), add_times.max_frame()});
        add_times.Clear();
      }
    }
    if (done % args.report_every == 0 || done == args.frames) {
      const DetectorStats s = detector.stats();
      const std::size_t rss = ResidentBytes();
      const double frames_since = static_cast<double>(query_ms.size());
      const double growth = static_cast<double>(rss) - static_cast<double>(rss_last);
      const double postings_since = static_cast<double>(s.postings - postings_last);
      std::printf("%8d %11zu %9.1f %14.0f %14.1f %10.3f %10.3f %7zu\n", done, s.postings, static_cast<double>(rss) / 1048576.0,
                  growth / frames_since, postings_since > 0 ? growth / postings_since : 0.0, internal::UpperMedian(query_ms),
                  internal::UpperMedian(total_ms), s.loops);
      std::fflush(stdout);
      rss_last = rss;
      postings_last = s.postings;
      query_ms.clear();
      total_ms.clear();
    }
  }
  const DetectorStats s = detector.stats();
  const double grown = static_cast<double>(ResidentBytes()) - static_cast<double>(rss_start);
  std::printf("\nquery time (median of the 1000 frames before):");
  for (const auto& [frames, ms] : marks) std::printf("  %dk frames %.3f ms", frames / 1000, ms);
  if (marks.empty()) std::printf(" (5k / 20k / 50k / 100k frames not reached)");
  if (!comparisons.empty()) std::printf("\ndatabase query on the drive's bags (median of 200 queries x 2 passes each, ms):");
  bool all_same = true;
  for (const Comparison& c : comparisons) {
    std::printf("\n  %6d frames: %.3f ms, before the flat arrays %.3f ms (%.2fx), results %s; adds since the last mark: max %.3f ms "
                "(frame %zu), p99 %.3f ms", c.frames, c.ms, c.reference_ms, c.reference_ms / std::max(1e-9, c.ms),
                c.same ? "identical" : "DIFFER", c.max_add_ms, c.max_add_frame, c.p99_add_ms);
    all_same = all_same && c.same;
  }
  if (all_add_times.count() > 0)
    std::printf("\nsingle Add of that database, all %zu frames: max %.3f ms (frame %zu), p99 %.3f ms", all_add_times.count(),
                all_add_times.max_ms(), all_add_times.max_frame(), all_add_times.p99_ms());
  std::printf("\nmemory: %.1f MiB grown over %zu frames = %.0f B/frame, %.1f B/posting (%zu postings, %.1f per frame)\n",
              grown / 1048576.0, s.frames, grown / static_cast<double>(s.frames), grown / static_cast<double>(std::max<std::size_t>(1, s.postings)),
              s.postings, static_cast<double>(s.postings) / static_cast<double>(s.frames));
  // What the data structures hold per feature (= per posting: every feature adds one posting
  // unless two features of a frame share a word): the feature (keypoint + descriptor) for
  // verification, the posting (frame, weight), the frame's word list, its direct-index entry.
  const double per_feature = static_cast<double>(sizeof(Keypoint) + sizeof(Descriptor256) + sizeof(FrameId) + sizeof(float) +
                                                 sizeof(WordId) + sizeof(std::uint32_t));
  std::printf("expected from the data structures: %.0f B per feature (keypoint %zu + descriptor %zu + posting %zu + word %zu + "
              "direct index %zu) + vector slack + the posting lists' spare room (up to a quarter + 2 a word)\n",
              per_feature, sizeof(Keypoint), sizeof(Descriptor256), sizeof(FrameId) + sizeof(float), sizeof(WordId), sizeof(std::uint32_t));
  std::printf("loops: %zu detections, %zu at the query's place (views sharing landmarks), %zu elsewhere; %zu of %zu revisit frames detected\n", right + wrong,
              right, wrong, revisit_loops, revisit_frames);
  return all_same ? kExitOk : 1;
}

}  // namespace

void AddSoakBench(CLI::App* bench, Action* action) {
  auto args = std::make_shared<SoakArgs>();
  CLI::App* soak = bench->add_subcommand("soak", "Long synthetic drive through the detector: memory and query time as the database grows");
  soak->add_option("--frames", args->frames, "Frames to process")->capture_default_str()->check(CLI::PositiveNumber);
  soak->add_option("--features", args->features, "Features per frame")->capture_default_str()->check(CLI::Range(10, 2000));
  soak->add_option("--report-every", args->report_every, "Print a line every N frames")->capture_default_str()->check(CLI::PositiveNumber);
  soak->add_option("--levels", args->levels, "Depth of the k=10 synthetic vocabulary")->capture_default_str()->check(CLI::Range(2, 6));
  soak->add_option("--revisit-every", args->revisit_every, "Frames between revisits of an earlier stretch")->capture_default_str()->check(CLI::Range(100, 1000000));
  soak->add_flag("!--no-compare", args->compare, "Skip the comparison with the query before the flat arrays (saves its memory)");
  soak->add_option("--seed", args->seed, "Seed of the vocabulary and the drive")->capture_default_str();
  soak->callback([action, args] { *action = [args] { return RunSoak(*args); }; });
}

}  // namespace loopdetect::cli
