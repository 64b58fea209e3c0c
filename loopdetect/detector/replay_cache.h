// Memo shared by detectors that replay the same frames with different decision settings
// (`loopdetect sweep`): bags of words per frame, database query results and geometric
// verifications per (query, candidate) pair. Whatever the settings, a detector using it takes
// exactly the decisions it would take without it: every entry is keyed by all the inputs it
// depends on, and frames are checked to be the same by a hash of their descriptors.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/database.h"
#include "loopdetect/features.h"
#include "loopdetect/geometric_verification.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/place_index.h"

namespace loopdetect {

// Safe to share between detectors running on different threads: every access holds `mutex`;
// values are computed outside it (two threads may compute the same entry; both get the same
// value, since every cached computation is deterministic).
class ReplayCache {
 public:
  std::mutex mutex;
  struct Transform {
    std::uint64_t descriptor_hash = 0;
    IndexedFrame frame;
  };
  // Frame f as described by an index (key: its Description(); frame f = the f-th frame processed).
  std::map<std::string, std::vector<Transform>> transforms;
  // (index description, frame, max results, last eligible frame) -> results.
  std::map<std::tuple<std::string, FrameId, int, std::int64_t>, std::vector<QueryResult>> queries;
  // (verification options + index key, query, candidate, with pose) -> result.
  std::map<std::tuple<std::string, FrameId, FrameId, bool>, GeometricVerificationResult> verifications;
  std::size_t hits = 0;
  std::size_t misses = 0;
};

// Every byte of the frame's descriptor rows (and, for kinds other than ORB, the kind and width).
std::uint64_t DescriptorHash(const Features& features, std::uint64_t seed = 0);

}  // namespace loopdetect
