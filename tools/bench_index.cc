// loopdetect bench index: the place-index methods side by side on the same frames and features:
// describe + add and query time per frame, and memory per frame, as the index grows to 1k / 5k /
// 20k frames, each beside the vocabulary tree measured in the same run.
//
// A sequence has fewer frames than the largest size: frames are reused cyclically, each later
// cycle with `--flip-bits` random bits of every descriptor flipped (seeded), so that the index
// sees near-duplicates rather than exact copies (an HBST leaf of identical descriptors could
// never split).
#include "tools/bench_index.h"

#include <algorithm>
#include <cstdio>
#include <iostream>

#include "loopdetect/config.h"
#include "loopdetect/core/random.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/features.h"
#include "loopdetect/place_index.h"
#include "loopdetect/vocabulary.h"
#include "tools/progress_bar.h"
#include "tools/run_setup.h"

namespace loopdetect::cli {
namespace {

using internal::MillisecondsSince;
using internal::SteadyClock;
using internal::UpperMedian;

struct Row {
  IndexMethod method;
  std::size_t frames = 0;
  double add_ms = 0.0;       // describe + add, median over the frames added up to this size
  double describe_ms = 0.0;  // describe of a query
  double query_ms = 0.0;     // query alone
  double bytes_per_frame = 0.0;
};

std::vector<Descriptor256> FrameDescriptors(const std::vector<Features>& features, std::size_t k, int flip_bits,
                                            std::uint64_t seed) {
  const std::size_t n = features.size();
  std::vector<Descriptor256> d = features[k % n].descriptors;
  if (k < n || flip_bits == 0) return d;
  internal::Random random(internal::DeriveSeed(seed, k));
  for (Descriptor256& x : d)
    for (int b = 0; b < flip_bits; ++b) {
      const int bit = static_cast<int>(random.Below(Descriptor256::kBits));
      x.words[static_cast<std::size_t>(bit >> 6)] ^= std::uint64_t{1} << (bit & 63);
    }
  return d;
}

}  // namespace

int RunIndexBench(const IndexBenchArgs& args) {
  if (args.sizes.empty()) throw InvalidArgumentError("--sizes needs at least one size");
  std::vector<int> sizes = args.sizes;
  std::sort(sizes.begin(), sizes.end());
  if (sizes.front() < 1) throw InvalidArgumentError("--sizes must be >= 1");
  std::vector<std::string> overrides = args.common.sets;
  AppendDatasetOverrides(args.common, &overrides);
  if (args.max_frames > 0) overrides.push_back("dataset.max_frames=" + std::to_string(args.max_frames));
  RunConfig config = LoadRunConfig(args.common.config, overrides);
  RequireOrbFeatures(config, "loopdetect bench index");
  std::vector<IndexMethod> methods;
  for (const std::string& m : args.methods) methods.push_back(ParseIndexMethod(m));
  const bool tree = std::find(methods.begin(), methods.end(), IndexMethod::kVocabularyTree) != methods.end();
  std::shared_ptr<const Vocabulary> vocabulary;
  if (tree) {
    if (args.common.vocabulary.empty()) throw InvalidArgumentError("bench index: the vocabulary_tree method needs --vocab FILE");
    vocabulary = std::make_shared<Vocabulary>(Vocabulary::Load(args.common.vocabulary));
    CheckDirectIndexLevel(config, *vocabulary, args.common.vocabulary);
  }
  const Dataset dataset = Dataset::Open(config.dataset);
  if (dataset.size() == 0) throw IoError(config.dataset.root + ": the dataset has no frames");
  std::vector<Features> features;
  {
    const FeatureExtractor extractor(config.features);
    ProgressBar bar("orb", dataset.size());
    for (std::size_t i = 0; i < dataset.size(); ++i) {
      features.push_back(extractor.Extract(dataset.LoadImage(i)));
      bar.Update(i + 1);
    }
    bar.Finish();
  }
  std::size_t total = 0;
  for (const Features& f : features) total += f.size();
  std::cerr << "bench index: " << dataset.size() << " frames (" << total / dataset.size() << " features each) reused up to "
            << sizes.back() << " frames, " << args.queries << " queries per size\n";

  std::vector<Row> rows;
  for (IndexMethod method : methods) {
    RunConfig c = config;
    c.index.method = method;
    std::unique_ptr<PlaceIndex> index = MakeRunIndex(c, vocabulary);
    ProgressBar bar(ToString(method), static_cast<std::size_t>(sizes.back()));
    std::vector<double> add_ms;
    for (int target : sizes) {
      while (index->size() < static_cast<std::size_t>(target)) {
        const std::vector<Descriptor256> d = FrameDescriptors(features, index->size(), args.flip_bits, args.seed);
        const auto start = SteadyClock::now();
        index->Add(index->Describe(d));
        add_ms.push_back(MillisecondsSince(start));
        bar.Update(index->size());
      }
      std::vector<double> describe_ms, query_ms;
      for (int q = 0; q < args.queries; ++q) {
        // Queries are fresh perturbations of stored frames: each has its earlier copies to find.
        const std::size_t k = index->size() + static_cast<std::size_t>(q) * 7919 % features.size();
        const std::vector<Descriptor256> d = FrameDescriptors(features, k, args.flip_bits, args.seed + 1);
        auto start = SteadyClock::now();
        const IndexedFrame frame = index->Describe(d);
        describe_ms.push_back(MillisecondsSince(start));
        start = SteadyClock::now();
        const auto results = index->Query(frame, c.detector.max_db_results, static_cast<std::int64_t>(index->size()) - 1);
        query_ms.push_back(MillisecondsSince(start));
        if (results.empty()) std::cerr << "warning: " << ToString(method) << ": empty query result\n";
      }
      rows.push_back({method, index->size(), UpperMedian(add_ms), UpperMedian(describe_ms), UpperMedian(query_ms),
                      static_cast<double>(index->MemoryBytes()) / static_cast<double>(index->size())});
    }
    bar.Finish();
  }

  auto baseline = [&](const Row& r) -> const Row* {
    for (const Row& b : rows)
      if (b.method == IndexMethod::kVocabularyTree && b.frames == r.frames) return &b;
    return nullptr;
  };
  std::printf("place index methods, median ms per frame (ratio to the vocabulary tree at the same size)\n");
  std::printf("  %-16s %8s %18s %18s %18s %20s\n", "method", "frames", "describe+add", "describe query", "query", "memory B/frame");
  for (const Row& r : rows) {
    const Row* b = baseline(r);
    auto cell = [&](double v, double base) {
      char s[64];
      if (b && base > 0) std::snprintf(s, sizeof(s), "%8.3f (%5.2fx)", v, v / base);
      else std::snprintf(s, sizeof(s), "%8.3f        ", v);
      return std::string(s);
    };
    char memory[64];
    if (b) std::snprintf(memory, sizeof(memory), "%10.0f (%5.2fx)", r.bytes_per_frame, r.bytes_per_frame / b->bytes_per_frame);
    else std::snprintf(memory, sizeof(memory), "%10.0f        ", r.bytes_per_frame);
    std::printf("  %-16s %8zu %18s %18s %18s %20s\n", ToString(r.method).c_str(), r.frames, cell(r.add_ms, b ? b->add_ms : 0).c_str(),
                cell(r.describe_ms, b ? b->describe_ms : 0).c_str(), cell(r.query_ms, b ? b->query_ms : 0).c_str(), memory);
  }
  return 0;
}

}  // namespace loopdetect::cli
