#include "tools/bench_float_vocab.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "loopdetect/core/random.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/descriptor_vocabulary.h"

namespace loopdetect::cli {
namespace {

struct FloatVocabBenchArgs {
  int rows = 100000;
  int dim = 64;
  int words = 256;
  int repeats = 3;
  int lloyd_iterations = 10;
  int batch = 1024;
  int batch_iterations = 100;
  std::uint64_t seed = 0;
};

// Rows around 2 x `words` random centres in [0, 1)^dim with Gaussian-like noise (sum of three
// uniforms, sigma 0.05): clustered as real descriptors are, with more modes than words.
DescriptorSet SyntheticRows(const FloatVocabBenchArgs& a) {
  internal::Random random(a.seed);
  std::vector<float> modes(static_cast<std::size_t>(2 * a.words) * static_cast<std::size_t>(a.dim));
  for (float& m : modes) m = static_cast<float>(random.Uniform());
  DescriptorSet s;
  s.kind = DescriptorKind::kLearned;
  s.width = a.dim;
  s.floats.reserve(static_cast<std::size_t>(a.rows) * static_cast<std::size_t>(a.dim));
  for (int i = 0; i < a.rows; ++i) {
    const std::size_t mode = random.Below(static_cast<std::uint64_t>(2 * a.words));
    for (int d = 0; d < a.dim; ++d) {
      const double noise = (random.Uniform() + random.Uniform() + random.Uniform() - 1.5) * 0.1;
      s.floats.push_back(modes[mode * static_cast<std::size_t>(a.dim) + static_cast<std::size_t>(d)] + static_cast<float>(noise));
    }
    s.keypoints.emplace_back();
  }
  return s;
}

// Mean squared L2 distance of a row to the centre of its word (words are nodes 1..k).
double MeanEnergy(const DescriptorVocabulary& v, const DescriptorSet& s) {
  double e = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i)
    e += SquaredL2(s.float_row(i), v.float_centre(static_cast<NodeId>(v.Quantize(s.float_row(i)) + 1)), s.width);
  return e / static_cast<double>(s.size());
}

int RunFloatVocabBench(const FloatVocabBenchArgs& a) {
  const DescriptorSet rows = SyntheticRows(a);
  DescriptorVocabularyOptions lloyd;
  lloyd.branching = a.words;
  lloyd.levels = 1;
  lloyd.max_iterations = a.lloyd_iterations;
  lloyd.seed = a.seed;
  DescriptorVocabularyOptions mini = lloyd;
  mini.mini_batch_size = a.batch;
  mini.mini_batch_iterations = a.batch_iterations;
  lloyd.Check();
  mini.Check();
  std::vector<double> lloyd_ms, mini_ms;
  double lloyd_energy = 0.0, mini_energy = 0.0;
  for (int r = 0; r < a.repeats; ++r) {  // interleaved, so that a drifting machine hits both
    auto start = internal::SteadyClock::now();
    const DescriptorVocabulary l = DescriptorVocabulary::Train({rows}, lloyd);
    lloyd_ms.push_back(internal::MillisecondsSince(start));
    start = internal::SteadyClock::now();
    const DescriptorVocabulary m = DescriptorVocabulary::Train({rows}, mini);
    mini_ms.push_back(internal::MillisecondsSince(start));
    if (r == 0) {
      lloyd_energy = MeanEnergy(l, rows);
      mini_energy = MeanEnergy(m, rows);
    }
  }
  const double l_ms = internal::UpperMedian(lloyd_ms), m_ms = internal::UpperMedian(mini_ms);
  std::printf("flat float vocabulary: %d rows x %d floats, %d words (median of %d interleaved runs)\n", a.rows, a.dim, a.words,
              a.repeats);
  std::printf("  %-44s %10s %14s\n", "training", "ms", "mean energy");
  std::printf("  %-44s %10.1f %14.5f\n", ("Lloyd, " + std::to_string(a.lloyd_iterations) + " iterations at most").c_str(), l_ms,
              lloyd_energy);
  std::printf("  %-44s %10.1f %14.5f\n",
              ("mini-batch, " + std::to_string(a.batch_iterations) + " batches of " + std::to_string(a.batch)).c_str(), m_ms, mini_energy);
  std::printf("  mini-batch / Lloyd: time %.3f, energy %.3f\n", m_ms / l_ms, mini_energy / lloyd_energy);
  return kExitOk;
}

}  // namespace

void AddFloatVocabBench(CLI::App* bench, Action* action) {
  auto args = std::make_shared<FloatVocabBenchArgs>();
  CLI::App* c = bench->add_subcommand("float-vocab", "Flat float vocabulary training: Lloyd's iterations beside mini-batch k-means");
  c->add_option("--rows", args->rows, "Synthetic training rows")->capture_default_str()->check(CLI::Range(2, 10000000));
  c->add_option("--dim", args->dim, "Floats per row")->capture_default_str()->check(CLI::Range(1, 4096));
  c->add_option("--words", args->words, "Words (k of a one-level vocabulary)")->capture_default_str()->check(CLI::Range(2, 1000000));
  c->add_option("--repeats", args->repeats, "Interleaved runs of each (median reported)")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--lloyd-iterations", args->lloyd_iterations, "Lloyd iterations at most")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--batch", args->batch, "Rows per mini-batch")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--batch-iterations", args->batch_iterations, "Mini-batches")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--seed", args->seed, "Seed of the rows and of both trainings")->capture_default_str();
  c->callback([action, args] { *action = [args] { return RunFloatVocabBench(*args); }; });
}

}  // namespace loopdetect::cli
