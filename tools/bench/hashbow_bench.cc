// Measurements behind HashBoW's defaults (not part of the build; see tools/bench/hashbow_README.md):
//   retrieval  UKBench-56 top-1 / mAP / N-S for bits, tables, scoring, weighting, selection
//   grouping   direct-index match counts vs exhaustive matching on same-object UKBench pairs
//   timing     describe+add and query time per frame at ~1k and ~5k frames, HashBoW vs Database
#include <time.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/random.h"
#include "loopdetect/database.h"
#include "loopdetect/features.h"
#include "loopdetect/geometric_verification.h"
#include "loopdetect/hashbow_index.h"
#include "loopdetect/retrieval_metrics.h"
#include "loopdetect/vocabulary.h"

using namespace loopdetect;

namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
// Thread CPU time, seconds: the machine is shared, wall time would measure the other jobs too.
double CpuNow() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

std::vector<Features> ExtractAll(const std::vector<std::string>& files, int num_features) {
  FeatureExtractorOptions fo;
  fo.num_features = num_features;
  FeatureExtractor fx(fo);
  std::vector<Features> out;
  for (const auto& f : files) out.push_back(fx.ExtractFromFile(f));
  return out;
}

RetrievalScores Retrieval(PlaceIndex* index, const std::vector<Features>& images, const std::vector<int>& groups) {
  for (const auto& f : images) index->Add(index->Describe(f.descriptors));
  std::vector<std::vector<int>> rankings;
  for (std::size_t q = 0; q < images.size(); ++q) {
    const IndexedFrame d = index->Describe(images[q].descriptors);
    std::vector<int> r;
    for (const QueryResult& x : index->Query(d, static_cast<int>(images.size()), static_cast<std::int64_t>(images.size())))
      if (x.frame != q) r.push_back(static_cast<int>(x.frame));
    rankings.push_back(r);
  }
  return ScoreRankings(rankings, groups);
}

RetrievalScores RetrievalDb(const std::shared_ptr<const Vocabulary>& voc, const std::vector<Features>& images,
                            const std::vector<int>& groups) {
  Database db(voc, 0);
  for (const auto& f : images) db.Add(f.descriptors);
  std::vector<std::vector<int>> rankings;
  for (std::size_t q = 0; q < images.size(); ++q) {
    std::vector<int> r;
    for (const QueryResult& x : db.Query(voc->Transform(images[q].descriptors), 56, 56))
      if (x.frame != q) r.push_back(static_cast<int>(x.frame));
    rankings.push_back(r);
  }
  return ScoreRankings(rankings, groups);
}

void Print(const std::string& name, const RetrievalScores& s) {
  std::printf("%-48s top1 %.3f  top5 %.3f  mAP %.3f  N-S %.2f\n", name.c_str(), s.top1_accuracy, s.top5_accuracy,
              s.mean_average_precision, s.ns_score);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "all";
  const std::string uk = "/work/shared/data/ukbench56/images/";
  std::vector<std::string> uk_files;
  std::vector<int> groups;
  for (int i = 0; i < 56; ++i) {
    char name[64];
    std::snprintf(name, sizeof(name), "ukbench%05d.jpg", i);
    uk_files.push_back(uk + name);
    groups.push_back(i / 4);
  }
  std::vector<std::string> kitti_files;
  for (int i = 0; i < 413; ++i) {
    char name[128];
    std::snprintf(name, sizeof(name), "data/kitti_demo/sequences/00/image_0/%06d.png", i);
    kitti_files.push_back(name);
  }
  const std::vector<Features> images = ExtractAll(uk_files, 1000);
  auto voc = std::make_shared<const Vocabulary>(Vocabulary::Load("data/kitti_demo/vocabulary.ldv"));
  std::printf("vocabulary k=%d L=%d words=%zu scoring=%s weighting=%s\n", voc->branching(), voc->levels(), voc->num_words(),
              ToString(voc->scoring()).c_str(), ToString(voc->weighting()).c_str());
  double mean_features = 0;
  for (const auto& f : images) mean_features += f.size() / 56.0;
  std::printf("ukbench56: %.0f features per image\n", mean_features);

  if (what == "all" || what == "retrieval") {
    Print("vocabulary tree (kitti_demo voc, L1 tf-idf)", RetrievalDb(voc, images, groups));
    // Trained bits: trained on the kitti_demo frames (another domain, no ukbench in training).
    std::vector<Descriptor256> training;
    {
      const std::vector<Features> kf = ExtractAll(kitti_files, 1000);
      for (const auto& f : kf) training.insert(training.end(), f.descriptors.begin(), f.descriptors.end());
      std::printf("training descriptors (kitti_demo): %zu\n", training.size());
    }
    for (int bits : {8, 10, 12, 14, 16, 20, 24}) {
      RetrievalScores mean;
      const int seeds = 5;
      for (int seed = 0; seed < seeds; ++seed) {
        HashBowOptions o;
        o.bits = bits;
        o.group_bits = 0;
        o.seed = seed;
        auto index = MakeHashBowIndex(o);
        const RetrievalScores s = Retrieval(index.get(), images, groups);
        mean.top1_accuracy += s.top1_accuracy / seeds;
        mean.top5_accuracy += s.top5_accuracy / seeds;
        mean.mean_average_precision += s.mean_average_precision / seeds;
        mean.ns_score += s.ns_score / seeds;
      }
      Print("random bits=" + std::to_string(bits) + " (mean of 5 seeds)", mean);
      for (int tables : {1, 2, 4}) {
        HashBowOptions o;
        o.bits = bits;
        o.group_bits = 0;
        o.num_tables = tables;
        o.bit_selection = HashBowBitSelection::kTrained;
        const double t0 = Now();
        const HashBowBits tb = TrainHashBowBits(training, bits, tables);
        const double t1 = Now();
        auto index = MakeHashBowIndex(o, tb);
        Print("trained bits=" + std::to_string(bits) + " tables=" + std::to_string(tables) + " (train " +
                  std::to_string(static_cast<int>((t1 - t0) * 1000)) + " ms)",
              Retrieval(index.get(), images, groups));
      }
    }
    for (int bits : {10, 12, 14, 16}) {
      for (int tables : {2, 4, 8}) {
        RetrievalScores mean;
        const int seeds = 5;
        for (int seed = 0; seed < seeds; ++seed) {
          HashBowOptions o;
          o.bits = bits;
          o.group_bits = 0;
          o.num_tables = tables;
          o.seed = seed;
          auto index = MakeHashBowIndex(o);
          const RetrievalScores s = Retrieval(index.get(), images, groups);
          mean.top1_accuracy += s.top1_accuracy / seeds;
          mean.top5_accuracy += s.top5_accuracy / seeds;
          mean.mean_average_precision += s.mean_average_precision / seeds;
          mean.ns_score += s.ns_score / seeds;
        }
        Print("random bits=" + std::to_string(bits) + " tables=" + std::to_string(tables) + " (5 seeds)", mean);
      }
    }
    for (ScoringType sc : {ScoringType::kL1, ScoringType::kL2, ScoringType::kDotProduct, ScoringType::kChiSquare,
                           ScoringType::kBhattacharyya}) {
      for (WeightingType w : {WeightingType::kTfIdf, WeightingType::kTf, WeightingType::kBinary, WeightingType::kIdf}) {
        RetrievalScores mean;
        const int seeds = 5;
        for (int seed = 0; seed < seeds; ++seed) {
          HashBowOptions o;
          o.bits = 12;
          o.group_bits = 0;
          o.scoring = sc;
          o.weighting = w;
          o.seed = seed;
          auto index = MakeHashBowIndex(o);
          const RetrievalScores s = Retrieval(index.get(), images, groups);
          mean.top1_accuracy += s.top1_accuracy / seeds;
          mean.mean_average_precision += s.mean_average_precision / seeds;
          mean.top5_accuracy += s.top5_accuracy / seeds;
          mean.ns_score += s.ns_score / seeds;
        }
        Print("bits=12 " + ToString(sc) + " " + ToString(w) + " (5 seeds)", mean);
      }
    }
  }

  if (what == "all" || what == "kitti") {
    // Loop retrieval on the data/kitti_demo sequence, online as a detector runs: each frame
    // queries the frames at least 10 before it, then is added. A frame is a revisit when such a
    // frame lies within 4 m (ground-truth poses); a hit when the best (or one of the best 5)
    // results lies within 8 m.
    std::vector<std::array<double, 3>> positions;
    {
      std::ifstream in("data/kitti_demo/poses/00.txt");
      double m[12];
      while (in >> m[0]) {
        for (int i = 1; i < 12; ++i) in >> m[i];
        positions.push_back({m[3], m[7], m[11]});
      }
    }
    const std::vector<Features> kf = ExtractAll(kitti_files, 1000);
    double mean_kf = 0;
    for (const auto& f : kf) mean_kf += f.size() / double(kf.size());
    std::printf("kitti_demo: %zu frames, %.0f features per frame\n", kf.size(), mean_kf);
    auto dist = [&](int a, int b) {
      double d = 0;
      for (int i = 0; i < 3; ++i) d += (positions[a][i] - positions[b][i]) * (positions[a][i] - positions[b][i]);
      return std::sqrt(d);
    };
    const int gap = 10;
    std::vector<bool> revisit(kf.size(), false);
    int revisits = 0;
    for (int k = 0; k < static_cast<int>(kf.size()); ++k) {
      for (int j = 0; j + gap <= k; ++j) revisit[k] = revisit[k] || dist(k, j) <= 4.0;
      revisits += revisit[k];
    }
    auto evaluate = [&](const std::string& name, const std::function<std::vector<QueryResult>(int)>& step) {
      int hit1 = 0, hit5 = 0, false1 = 0;
      double score_revisit = 0, score_other = 0;
      for (int k = 0; k < static_cast<int>(kf.size()); ++k) {
        const std::vector<QueryResult> r = step(k);
        if (r.empty()) continue;
        bool h1 = dist(k, r[0].frame) <= 8.0, h5 = false;
        for (std::size_t i = 0; i < r.size() && i < 5; ++i) h5 = h5 || dist(k, r[i].frame) <= 8.0;
        if (revisit[k]) {
          hit1 += h1;
          hit5 += h5;
          score_revisit += r[0].score;
        } else {
          false1 += 0;
          score_other += r[0].score;
        }
      }
      std::printf("%-40s revisits %d: top-1 hit %d (%.0f%%), top-5 hit %d (%.0f%%)\n", name.c_str(), revisits, hit1,
                  100.0 * hit1 / revisits, hit5, 100.0 * hit5 / revisits);
    };
    {
      Database db(voc, 2);
      evaluate("vocabulary tree (kitti_demo vocabulary)", [&](int k) {
        const BowVector bow = voc->Transform(kf[k].descriptors);
        auto r = db.Query(bow, 5, k - gap);
        db.Add(kf[k].descriptors);
        return r;
      });
    }
    std::vector<Descriptor256> uk_training;
    for (const auto& f : images) uk_training.insert(uk_training.end(), f.descriptors.begin(), f.descriptors.end());
    for (int bits : {12, 16, 20, 24}) {
      for (int tables : {1, 2, 4}) {
        for (int trained = 0; trained < 4; ++trained) {  // 0..2: random seeds 0..2; 3: trained
          HashBowOptions o;
          o.bits = bits;
          o.num_tables = tables;
          o.seed = trained;
          std::unique_ptr<PlaceIndex> index;
          if (trained == 3) {
            o.bit_selection = HashBowBitSelection::kTrained;
            index = MakeHashBowIndex(o, TrainHashBowBits(uk_training, bits, tables));
          } else {
            index = MakeHashBowIndex(o);
          }
          evaluate("hashbow " + std::string(trained == 3 ? "trained(ukbench)" : "random seed " + std::to_string(trained)) + " bits=" + std::to_string(bits) +
                       " tables=" + std::to_string(tables),
                   [&](int k) {
                     const IndexedFrame f = index->Describe(kf[k].descriptors);
                     auto r = index->Query(f, 5, k - gap);
                     index->Add(f);
                     return r;
                   });
        }
      }
    }
  }

  if (what == "all" || what == "grouping") {
    // Same-object pairs: views 0-1, 1-2, 2-3 of each object.
    GeometricVerificationOptions exhaustive;
    exhaustive.method = MatchingMethod::kExhaustive;
    GeometricVerificationOptions direct;
    direct.method = MatchingMethod::kDirectIndex;
    GeometricVerifier ve(exhaustive), vd(direct);
    for (int bits : {12, 16}) {
      for (int gb : {0, 2, 3, 4, 5, 6, 8, 10, 12}) {
        if (gb > bits) continue;
        double total_ex = 0, total_di = 0, total_common = 0, comparisons = 0;
        for (int seed = 0; seed < 3; ++seed) {
          HashBowOptions o;
          o.bits = bits;
          o.group_bits = gb;
          o.seed = seed;
          auto index = MakeHashBowIndex(o);
          for (int obj = 0; obj < 14; ++obj) {
            for (int v = 0; v < 3; ++v) {
              const Features& a = images[obj * 4 + v];
              const Features& b = images[obj * 4 + v + 1];
              const FeatureVector fa = index->Describe(a.descriptors).groups, fb = index->Describe(b.descriptors).groups;
              const auto me = ve.Match(a, FeatureVector{}, b, FeatureVector{});
              const auto md = vd.Match(a, fa, b, fb);
              std::map<int, int> ex;
              for (const auto& m : me) ex[m.query_index] = m.match_index;
              int common = 0;
              for (const auto& m : md) common += ex.count(m.query_index) && ex[m.query_index] == m.match_index;
              total_ex += me.size();
              total_di += md.size();
              total_common += common;
              // Descriptor comparisons: sum over shared groups of |A_g| |B_g|.
              std::size_t i = 0, j = 0;
              while (i < fa.nodes.size() && j < fb.nodes.size()) {
                if (fa.nodes[i] < fb.nodes[j]) ++i;
                else if (fb.nodes[j] < fa.nodes[i]) ++j;
                else comparisons += double(fa.count_of(i)) * fb.count_of(j), ++i, ++j;
              }
            }
          }
        }
        const double pairs = 3 * 14 * 3;
        std::printf("bits=%d group_bits=%2d: matches exhaustive %.1f direct %.1f (same as exhaustive %.1f = %.0f%%) comparisons %.0f per pair\n",
                    bits, gb, total_ex / pairs, total_di / pairs, total_common / pairs, 100.0 * total_common / total_ex,
                    comparisons / pairs);
      }
    }
    // Verification outcome (fundamental-matrix RANSAC, min 12 inliers) on the same-object pairs
    // and on 42 different-object pairs (view v of object o against view v of object o + 1).
    {
      GeometricVerifier vfe(exhaustive), vfd(direct);
      auto run = [&](const std::string& name, const std::function<FeatureVector(const Features&)>& groups_of, bool use_direct) {
        int same_ok = 0, diff_ok = 0;
        double same_inliers = 0, diff_inliers = 0;
        for (int obj = 0; obj < 14; ++obj) {
          for (int v = 0; v < 3; ++v) {
            const Features& a = images[obj * 4 + v];
            const Features& b = images[obj * 4 + v + 1];
            const Features& c = images[((obj + 1) % 14) * 4 + v];
            const FeatureVector fa = groups_of(a), fb = groups_of(b), fc = groups_of(c);
            const auto rs = use_direct ? vfd.Verify(a, fa, b, fb) : vfe.Verify(a, {}, b, {});
            const auto rd = use_direct ? vfd.Verify(a, fa, c, fc) : vfe.Verify(a, {}, c, {});
            same_ok += rs.verified;
            diff_ok += rd.verified;
            same_inliers += rs.num_inliers;
            diff_inliers += rd.num_inliers;
          }
        }
        std::printf("%-34s same object: verified %2d/42, inliers %.1f | different: verified %2d/42, inliers %.1f\n", name.c_str(),
                    same_ok, same_inliers / 42, diff_ok, diff_inliers / 42);
      };
      run("exhaustive", [](const Features&) { return FeatureVector{}; }, false);
      for (int gb : {2, 4, 5, 6, 8, 10}) {
        for (int seed = 0; seed < 3; ++seed) {
          HashBowOptions o;
          o.group_bits = gb;
          o.seed = seed;
          auto index = MakeHashBowIndex(o);
          run("hashbow group_bits=" + std::to_string(gb) + " seed=" + std::to_string(seed),
              [&](const Features& f) { return index->Describe(f.descriptors).groups; }, true);
        }
      }
      for (int up : {2, 3}) {
        run("tree levels_up=" + std::to_string(up), [&](const Features& f) {
          BowVector bow;
          FeatureVector fv;
          voc->Transform(f.descriptors, up, &bow, &fv);
          return fv;
        }, true);
      }
    }
    // The vocabulary tree's direct index (DLoopDetector: 2 levels up) on the same pairs.
    for (int up : {0, 1, 2, 3}) {
      if (up >= voc->levels()) continue;
      double total_ex = 0, total_di = 0, total_common = 0;
      for (int obj = 0; obj < 14; ++obj) {
        for (int v = 0; v < 3; ++v) {
          const Features& a = images[obj * 4 + v];
          const Features& b = images[obj * 4 + v + 1];
          BowVector ba, bb;
          FeatureVector fa, fb;
          voc->Transform(a.descriptors, up, &ba, &fa);
          voc->Transform(b.descriptors, up, &bb, &fb);
          const auto me = ve.Match(a, FeatureVector{}, b, FeatureVector{});
          const auto md = vd.Match(a, fa, b, fb);
          std::map<int, int> ex;
          for (const auto& m : me) ex[m.query_index] = m.match_index;
          int common = 0;
          for (const auto& m : md) common += ex.count(m.query_index) && ex[m.query_index] == m.match_index;
          total_ex += me.size();
          total_di += md.size();
          total_common += common;
        }
      }
      const double pairs = 14 * 3;
      std::printf("vocabulary tree levels_up=%d: matches exhaustive %.1f direct %.1f (same as exhaustive %.1f = %.0f%%)\n", up,
                  total_ex / pairs, total_di / pairs, total_common / pairs, 100.0 * total_common / total_ex);
    }
  }

  if (what == "all" || what == "timing") {
    // Frames: the 56 UKBench images (1000 features each) with every bit flipped with
    // probability 0.1, so that no two frames are equal (timing only).
    const int total = 5000;
    std::vector<std::vector<Descriptor256>> frames;
    internal::Random random(7);
    for (int k = 0; k < total; ++k) {
      std::vector<Descriptor256> d = images[k % 56].descriptors;
      for (auto& x : d)
        for (int b = 0; b < 256; ++b)
          if (random.Below(10) == 0) x.words[b >> 6] ^= std::uint64_t{1} << (b & 63);
      frames.push_back(std::move(d));
    }
    auto report = [](const std::string& name, const std::vector<double>& add, const std::vector<double>& query, std::size_t mem) {
      auto mean = [](const std::vector<double>& v, int from, int to) {
        double s = 0;
        for (int i = from; i < to; ++i) s += v[i];
        return 1000.0 * s / (to - from);
      };
      std::printf("%-34s describe+add ms: @1k %.3f @5k %.3f | query ms: @1k %.3f @5k %.3f | memory %.1f MB\n", name.c_str(),
                  mean(add, 900, 1000), mean(add, 4900, 5000), mean(query, 900, 1000), mean(query, 4900, 5000), mem / 1e6);
    };
    {
      Database db(voc, 2);
      std::vector<double> add(total), query(total);
      for (int k = 0; k < total; ++k) {
        double t0 = CpuNow();
        BowVector bow;
        FeatureVector fv;
        voc->Transform(frames[k], 2, &bow, &fv);
        double t1 = CpuNow();
        db.Query(bow, 50, k - 1);
        double t2 = CpuNow();
        db.Add(bow, fv);
        double t3 = CpuNow();
        add[k] = (t1 - t0) + (t3 - t2);
        query[k] = t2 - t1;
      }
      // Database reports no size: its postings (8 bytes) + frame word lists (4 bytes) + direct index.
      std::size_t mem = db.num_postings() * 12;
      for (FrameId f = 0; f < db.size(); ++f)
        mem += 4 * (db.direct_index(f).nodes.size() + db.direct_index(f).offsets.size() + db.direct_index(f).feature_indices.size());
      report("vocabulary tree (" + std::to_string(voc->num_words()) + " words)", add, query, mem);
    }
    for (int bits : {8, 12, 16, 20}) {
      if (bits == 20 && what != "all") continue;
      for (int tables : {1, 2, 4}) {
        if (tables > 1 && bits != 12 && bits != 16) continue;
        HashBowOptions o;
        o.bits = bits;
        o.num_tables = tables;
        auto index = MakeHashBowIndex(o);
        std::vector<double> add(total), query(total);
        for (int k = 0; k < total; ++k) {
          double t0 = CpuNow();
          const IndexedFrame f = index->Describe(frames[k]);
          double t1 = CpuNow();
          index->Query(f, 50, k - 1);
          double t2 = CpuNow();
          index->Add(f);
          double t3 = CpuNow();
          add[k] = (t1 - t0) + (t3 - t2);
          query[k] = t2 - t1;
        }
        report("hashbow random bits=" + std::to_string(bits) + " tables=" + std::to_string(tables), add, query, index->MemoryBytes());
      }
    }
  }
  return 0;
}
