// Measurement behind HbstOptions' defaults (not part of the build; not a test). Build by hand
// after building the library:
//   g++ -O2 -std=c++17 -mpopcnt -Iinclude -I. tools/bench/hbst_measure.cc build/libloopdetect_eval.a build/libloopdetect_core.a \
//     $(pkg-config --libs opencv4) -lpthread -o build/hbst_measure
// extract <out.bin> <frames> <seed> <image>...: ORB (FeatureExtractor defaults, 1000 features) of
//   `frames` random similarity warps (rotation +-15 deg, scale 0.8..1.25, shift +-40 px, gain
//   0.7..1.3, offset +-20) of the images, cycling through them; per frame its source image.
// measure <in.bin> <queries> <checkpoints,...> <leaf,...> <tolerance,...> <distance,...>:
//   the last `queries` frames are queries, the others are added in order; at each checkpoint
//   (number of added frames) reports add and query time, and against brute force over all
//   added descriptors: NN recall (query descriptors whose nearest neighbour is within the
//   threshold and whose leaf holds a descriptor at that distance), vote recall (HBST votes /
//   brute-force votes) and top-1 source agreement.
// geometry <in.bin> <frames> <queries> <leaf>: correct matches (by the known warps) between the
//   last `queries` frames and the first `frames` of the same source, per Hamming threshold, and
//   the fraction of correct ones in the same HBST leaf.
#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "loopdetect/features.h"
#include "loopdetect/hbst_index.h"
#include "loopdetect/index/hbst_tree.h"

using namespace loopdetect;

namespace {

struct Frames {
  std::vector<std::uint32_t> source;
  std::vector<std::vector<Descriptor256>> descriptors;
  // Files with kGeometry: per frame the warp (2x3, source -> frame pixels) and keypoint centres.
  std::vector<std::array<double, 6>> warp;
  std::vector<std::vector<std::pair<float, float>>> keypoints;
};
constexpr std::uint64_t kGeometry = std::uint64_t{1} << 63;

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double Seconds() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

int Extract(const std::string& out, int frames, unsigned seed, const std::vector<std::string>& images) {
  std::vector<cv::Mat> grey;
  for (const auto& path : images) {
    cv::Mat im = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (im.empty()) continue;
    if (im.cols > 640) cv::resize(im, im, cv::Size(640, im.rows * 640 / im.cols), 0, 0, cv::INTER_AREA);
    grey.push_back(im);
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-15, 15), scale(0.8, 1.25), shift(-40, 40), gain(0.7, 1.3), offset(-20, 20);
  FeatureExtractor extractor;
  std::ofstream file(out, std::ios::binary);
  const std::uint64_t n = static_cast<std::uint64_t>(frames) | kGeometry;
  file.write(reinterpret_cast<const char*>(&n), 8);
  double start = Seconds();
  for (int f = 0; f < frames; ++f) {
    const std::uint32_t s = static_cast<std::uint32_t>(rng() % grey.size());
    const cv::Mat& im = grey[s];
    cv::Mat m = cv::getRotationMatrix2D(cv::Point2f(im.cols / 2.f, im.rows / 2.f), angle(rng), scale(rng));
    m.at<double>(0, 2) += shift(rng);
    m.at<double>(1, 2) += shift(rng);
    cv::Mat warped;
    cv::warpAffine(im, warped, m, im.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
    warped.convertTo(warped, CV_8U, gain(rng), offset(rng));
    const Features features = extractor.Extract(warped);
    const std::uint32_t count = static_cast<std::uint32_t>(features.descriptors.size());
    file.write(reinterpret_cast<const char*>(&s), 4);
    file.write(reinterpret_cast<const char*>(&count), 4);
    file.write(reinterpret_cast<const char*>(features.descriptors.data()), count * sizeof(Descriptor256));
    file.write(reinterpret_cast<const char*>(m.ptr<double>(0)), 3 * sizeof(double));
    file.write(reinterpret_cast<const char*>(m.ptr<double>(1)), 3 * sizeof(double));
    for (const Keypoint& k : features.keypoints) {
      file.write(reinterpret_cast<const char*>(&k.x), 4);
      file.write(reinterpret_cast<const char*>(&k.y), 4);
    }
    if ((f + 1) % 1000 == 0) std::fprintf(stderr, "%d frames, %.1f s\n", f + 1, Seconds() - start);
  }
  std::printf("%zu images, %d frames\n", grey.size(), frames);
  return 0;
}

Frames Load(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  std::uint64_t n = 0;
  file.read(reinterpret_cast<char*>(&n), 8);
  const bool geometry = (n & kGeometry) != 0;
  n &= ~kGeometry;
  Frames frames;
  for (std::uint64_t f = 0; f < n; ++f) {
    std::uint32_t s = 0, count = 0;
    file.read(reinterpret_cast<char*>(&s), 4);
    file.read(reinterpret_cast<char*>(&count), 4);
    std::vector<Descriptor256> d(count);
    file.read(reinterpret_cast<char*>(d.data()), count * sizeof(Descriptor256));
    if (geometry) {
      std::array<double, 6> w;
      file.read(reinterpret_cast<char*>(w.data()), sizeof(w));
      std::vector<std::pair<float, float>> k(count);
      for (auto& p : k) {
        file.read(reinterpret_cast<char*>(&p.first), 4);
        file.read(reinterpret_cast<char*>(&p.second), 4);
      }
      frames.warp.push_back(w);
      frames.keypoints.push_back(std::move(k));
    }
    frames.source.push_back(s);
    frames.descriptors.push_back(std::move(d));
  }
  return frames;
}

template <typename T>
std::vector<T> List(const std::string& s) {
  std::vector<T> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(static_cast<T>(std::stod(item)));
  return out;
}

// Brute force of one query frame against the first `n` frames: per query descriptor, its
// nearest-neighbour distance and the frames it has a descriptor within `max_distance` of.
struct Truth {
  std::vector<int> nn;                           // per query descriptor
  std::vector<std::vector<std::pair<FrameId, int>>> frames;  // (frame, min distance <= max considered)
};

Truth BruteForce(const Frames& frames, std::size_t n, const std::vector<Descriptor256>& query, int max_distance) {
  Truth t;
  t.nn.assign(query.size(), 1000);
  t.frames.resize(query.size());
  for (std::size_t i = 0; i < query.size(); ++i) {
    for (FrameId f = 0; f < n; ++f) {
      int best = 1000;
      for (const auto& d : frames.descriptors[f]) best = std::min(best, HammingDistance(query[i], d));
      t.nn[i] = std::min(t.nn[i], best);
      if (best <= max_distance) t.frames[i].emplace_back(f, best);
    }
  }
  return t;
}

int Measure(const std::string& path, int queries, const std::vector<int>& checkpoints, const std::vector<int>& leaves,
            const std::vector<double>& tolerances, const std::vector<int>& distances, int recall_queries) {
  const Frames frames = Load(path);
  const std::size_t total = frames.descriptors.size();
  const std::size_t first_query = total - queries;
  std::size_t descriptors = 0;
  for (const auto& d : frames.descriptors) descriptors += d.size();
  std::printf("%zu frames, %.1f descriptors per frame\n", total, static_cast<double>(descriptors) / total);
  const int max_considered = *std::max_element(distances.begin(), distances.end());
  // Brute force per checkpoint (independent of the options), for the first recall_queries.
  std::vector<std::vector<Truth>> truth(checkpoints.size());
  for (std::size_t c = 0; c < checkpoints.size(); ++c) {
    if (static_cast<std::size_t>(checkpoints[c]) * 1000 > 6000000) continue;  // too slow beyond ~6M descriptors
    const double start = Seconds();
    for (int q = 0; q < recall_queries; ++q)
      truth[c].push_back(BruteForce(frames, checkpoints[c], frames.descriptors[first_query + q], max_considered));
    std::fprintf(stderr, "brute force at %d frames: %.1f s\n", checkpoints[c], Seconds() - start);
  }
  std::printf("frames leaf tol dist | add_ms/frame(mean,last10%%) describe_ms query_ms | leaves depth_mean MB oversized(leaves,entry_fraction,at_max_depth) | nn_recall vote_recall top1_src(hbst,bf)\n");
  for (const int leaf : leaves) {
    for (const double tol : tolerances) {
      for (const int dist : distances) {
        HbstOptions o;
        o.max_leaf_size = leaf;
        o.split_balance_tolerance = tol;
        o.max_distance = dist;
        auto index = MakeHbstIndex(o);
        internal::HbstTree tree(o);  // grown alongside to read leaf sizes and depths
        std::size_t added = 0;
        double add_seconds = 0;
        for (std::size_t c = 0; c < checkpoints.size(); ++c) {
          const std::size_t target = std::min<std::size_t>(checkpoints[c], first_query);
          const std::size_t tail_from = added + (target - added) * 9 / 10;
          double tail_seconds = 0;
          for (; added < target; ++added) {
            const double t0 = Seconds();
            index->Add(index->Describe(frames.descriptors[added]));
            const double dt = Seconds() - t0;
            add_seconds += dt;
            if (added >= tail_from) tail_seconds += dt;
            tree.AddFrame(static_cast<FrameId>(added), frames.descriptors[added].data(), frames.descriptors[added].size());
          }
          double describe_seconds = 0, query_seconds = 0;
          std::vector<double> query_times;
          std::vector<std::vector<QueryResult>> results;
          for (int q = 0; q < queries; ++q) {
            const double t0 = Seconds();
            const IndexedFrame described = index->Describe(frames.descriptors[first_query + q]);
            const double t1 = Seconds();
            results.push_back(index->Query(described, 10, static_cast<std::int64_t>(added) - 1));
            query_seconds += Seconds() - t1;
            query_times.push_back(Seconds() - t1);
            describe_seconds += t1 - t0;
          }
          int top1_all = 0;
          for (int q = 0; q < queries; ++q)
            top1_all += !results[q].empty() && frames.source[results[q][0].frame] == frames.source[first_query + q];
          double depth_sum = 0;
          std::size_t leaf_count = 0, entries = 0, oversized = 0, oversized_entries = 0, at_max_depth = 0;
          for (std::uint32_t n = 0; n < tree.num_nodes(); ++n)
            if (tree.is_leaf(n)) {
              depth_sum += tree.depth(n) * static_cast<double>(tree.leaf(n).size);
              entries += tree.leaf(n).size;
              ++leaf_count;
              if (tree.leaf(n).size > static_cast<std::size_t>(leaf)) {
                ++oversized;
                oversized_entries += tree.leaf(n).size;
                if (tree.depth(n) >= o.max_depth) ++at_max_depth;
              }
            }
          // Recall against brute force.
          std::size_t nn_true = 0, nn_found = 0, bf_votes = 0, hbst_votes = 0;
          int top1_hbst = 0, top1_bf = 0, top1_n = 0;
          for (std::size_t q = 0; q < truth[c].size(); ++q) {
            const auto& query = frames.descriptors[first_query + q];
            const Truth& t = truth[c][q];
            std::vector<int> bf_frame_votes(added, 0);
            for (std::size_t i = 0; i < query.size(); ++i) {
              const auto view = tree.leaf(tree.Descend(query[i]));
              int leaf_min = 1000;
              for (std::size_t j = 0; j < view.size; ++j) leaf_min = std::min(leaf_min, HammingDistance(query[i], view.entries[j].descriptor));
              if (t.nn[i] <= dist) {
                ++nn_true;
                if (leaf_min == t.nn[i]) ++nn_found;
              }
              for (const auto& [f, d] : t.frames[i])
                if (d <= dist) {
                  ++bf_votes;
                  ++bf_frame_votes[f];
                }
            }
            // Every HBST vote is a brute-force vote: the full ranking counts them.
            const auto full = index->Query(index->Describe(query), 1 << 30, static_cast<std::int64_t>(added) - 1);
            for (const auto& r : full) hbst_votes += static_cast<std::size_t>(r.score * query.size() + 0.5);
            const std::uint32_t src = frames.source[first_query + q];
            if (!full.empty()) top1_hbst += frames.source[full[0].frame] == src;
            const auto bf_best = std::max_element(bf_frame_votes.begin(), bf_frame_votes.end()) - bf_frame_votes.begin();
            top1_bf += frames.source[bf_best] == src;
            ++top1_n;
          }
          std::printf("%6zu %4d %.2f %2d | %.3f %.3f %.3f %.3f(median %.3f) | %zu %.1f %.0f over=%zu(%.2f,%zu@depth) | ", added, leaf, tol, dist, 1e3 * add_seconds / added,
                      1e3 * tail_seconds / std::max<std::size_t>(1, target - tail_from), 1e3 * describe_seconds / queries,
                      1e3 * query_seconds / queries, 1e3 * Median(query_times), leaf_count, depth_sum / std::max<std::size_t>(1, entries),
                      index->MemoryBytes() / 1e6, oversized, static_cast<double>(oversized_entries) / std::max<std::size_t>(1, entries),
                      at_max_depth);
          std::printf("top1_src_all=%d/%d | ", top1_all, queries);
          if (top1_n > 0)
            std::printf("%.3f %.3f %d/%d %d/%d\n", static_cast<double>(nn_found) / std::max<std::size_t>(1, nn_true),
                        static_cast<double>(hbst_votes) / std::max<std::size_t>(1, bf_votes), top1_hbst, top1_n, top1_bf, top1_n);
          else
            std::printf("-\n");
          std::fflush(stdout);
        }
      }
    }
  }
  return 0;
}

// Correct matches (keypoints agree with the known warps within 3 px) between each query and the
// added frames of the same source image: per distance threshold, how many nearest-neighbour
// matches are correct, and how many correct ones fall in the same HBST leaf (what the direct
// index lets verification compare).
int Geometry(const std::string& path, int db_frames, int queries, int leaf) {
  const Frames frames = Load(path);
  if (frames.warp.empty()) {
    std::fprintf(stderr, "%s has no geometry\n", path.c_str());
    return 1;
  }
  HbstOptions o;
  o.max_leaf_size = leaf;
  internal::HbstTree tree(o);
  for (int f = 0; f < db_frames; ++f) tree.AddFrame(f, frames.descriptors[f].data(), frames.descriptors[f].size());
  const int thresholds[] = {16, 25, 32, 40, 50, 64};
  std::size_t nn[6] = {}, correct[6] = {}, same_leaf[6] = {}, pairs = 0;
  const std::size_t first_query = frames.descriptors.size() - queries;
  auto invert = [](const std::array<double, 6>& m) {
    const double det = m[0] * m[4] - m[1] * m[3];
    std::array<double, 6> r{m[4] / det, -m[1] / det, 0, -m[3] / det, m[0] / det, 0};
    r[2] = -(r[0] * m[2] + r[1] * m[5]);
    r[5] = -(r[3] * m[2] + r[4] * m[5]);
    return r;
  };
  for (std::size_t q = first_query; q < frames.descriptors.size(); ++q) {
    const auto& qd = frames.descriptors[q];
    std::vector<std::uint32_t> q_leaf(qd.size());
    tree.DescendAll(qd.data(), qd.size(), q_leaf.data());
    const std::array<double, 6> to_source = invert(frames.warp[q]);
    for (int f = 0; f < db_frames; ++f) {
      if (frames.source[f] != frames.source[q]) continue;
      ++pairs;
      const auto& fd = frames.descriptors[f];
      const auto& w = frames.warp[f];
      for (std::size_t i = 0; i < qd.size(); ++i) {
        int best = 1000;
        std::size_t best_j = 0;
        for (std::size_t j = 0; j < fd.size(); ++j) {
          const int d = HammingDistance(qd[i], fd[j]);
          if (d < best) {
            best = d;
            best_j = j;
          }
        }
        const auto [qx, qy] = frames.keypoints[q][i];
        const double sx = to_source[0] * qx + to_source[1] * qy + to_source[2], sy = to_source[3] * qx + to_source[4] * qy + to_source[5];
        const double fx = w[0] * sx + w[1] * sy + w[2], fy = w[3] * sx + w[4] * sy + w[5];
        const auto [kx, ky] = frames.keypoints[f][best_j];
        const bool ok = std::hypot(fx - kx, fy - ky) < 3.0;
        const bool leaf_ok = tree.Descend(fd[best_j]) == q_leaf[i];
        for (int t = 0; t < 6; ++t) {
          if (best > thresholds[t]) continue;
          ++nn[t];
          correct[t] += ok;
          same_leaf[t] += ok && leaf_ok;
        }
      }
    }
  }
  std::printf("%d frames, %d queries, leaf %d, %zu same-source pairs\n", db_frames, queries, leaf, pairs);
  std::printf("thr | NN matches/pair  correct/pair  precision | correct in same leaf\n");
  for (int t = 0; t < 6; ++t)
    std::printf("%3d | %8.1f %8.1f %6.3f | %.3f\n", thresholds[t], static_cast<double>(nn[t]) / pairs, static_cast<double>(correct[t]) / pairs,
                static_cast<double>(correct[t]) / std::max<std::size_t>(1, nn[t]), static_cast<double>(same_leaf[t]) / std::max<std::size_t>(1, correct[t]));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 5 && std::string(argv[1]) == "extract")
    return Extract(argv[2], std::atoi(argv[3]), static_cast<unsigned>(std::atoi(argv[4])), std::vector<std::string>(argv + 5, argv + argc));
  if (argc == 9 && std::string(argv[1]) == "measure")
    return Measure(argv[2], std::atoi(argv[3]), List<int>(argv[4]), List<int>(argv[5]), List<double>(argv[6]), List<int>(argv[7]),
                   std::atoi(argv[8]));
  if (argc == 6 && std::string(argv[1]) == "geometry") return Geometry(argv[2], std::atoi(argv[3]), std::atoi(argv[4]), std::atoi(argv[5]));
  std::fprintf(stderr, "usage: extract <out.bin> <frames> <seed> <image>... | measure <in.bin> <queries> <checkpoints> <leaves> "
                       "<tolerances> <distances> <recall_queries>\n");
  return 2;
}
