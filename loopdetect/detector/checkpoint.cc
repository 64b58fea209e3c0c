// LoopDetector checkpoints: everything Process() depends on, so that a run loaded from a
// checkpoint continues exactly as if it had never stopped.
//   magic "LDCKPT\r\n", version, the options that made it ("key=value" pairs), index (its
//   description, then its body), per frame (timestamp, keyframe id, keypoints, descriptors,
//   odometry), the previous frame's bag of words (full precision), the temporal window, every result.
#include <cmath>
#include <type_traits>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/checksum.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/detector/loop_detector_impl.h"
#include "loopdetect/detector/options_record.h"
#include "loopdetect/errors.h"
#include "loopdetect/verification/matching.h"
#include "loopdetect/vocabulary_tree_index.h"

namespace loopdetect {
namespace {

const char kCheckpointMagic[8] = {'L', 'D', 'C', 'K', 'P', 'T', '\r', '\n'};
// 2: DetectionResult::confirmed_frame, neighbour_inlier_ratio; 3: odometry, localisation fields;
// 4: any place index, led by its description; neighbour_inlier_ratio gone with its option;
// 5: the options that made it, keyframe ids, DetectionResult::query_id / match_id, features
//    optional (a flag; without them each frame has its feature count and hash)
// 6: each frame's descriptor kind and width, then its ORB, binary or float rows
// 7: the metric pose of a localised result
constexpr std::uint32_t kCheckpointVersion = 8;  // 8: the metric pose's covariance

static_assert(std::is_trivially_copyable<Keypoint>::value, "keypoints are written raw");
static_assert(std::is_trivially_copyable<FeatureMatch>::value, "matches are written raw");

void PutMatrix(internal::BinaryWriter* out, const Eigen::Matrix3d& m) { out->PutBytes(m.data(), sizeof(double) * 9); }
void GetMatrix(internal::BinaryReader* in, Eigen::Matrix3d* m) { in->GetBytes(m->data(), sizeof(double) * 9); }

void PutResult(internal::BinaryWriter* out, const DetectionResult& r) {
  out->Put<std::int32_t>(static_cast<std::int32_t>(r.status));
  out->Put(r.query);
  out->Put<std::int64_t>(r.query_id);
  out->Put(r.timestamp_s);
  out->Put(r.match);
  out->Put<std::int64_t>(r.match_id);
  out->Put(r.candidate);
  out->Put(r.score);
  out->Put(r.expected_score);
  out->Put(r.nss);
  out->Put(r.island_first);
  out->Put(r.island_last);
  out->Put(r.island_score);
  out->Put<std::int32_t>(r.consistent_entries);
  out->Put<std::int32_t>(r.num_features);
  out->Put<std::int32_t>(r.candidates_verified);
  out->Put(r.inlier_flow_px);
  out->Put<std::int64_t>(r.confirmed_frame);
  out->Put<std::int32_t>(r.localisation_views);
  out->Put<std::uint8_t>(r.localisation_metric);
  out->Put(r.loop_distance);
  out->Put(r.path_offset);
  out->Put<std::uint8_t>(r.has_metric_pose);
  PutMatrix(out, r.metric_rotation);
  out->PutBytes(r.metric_translation.data(), sizeof(double) * 3);
  out->PutBytes(r.metric_covariance.data(), sizeof(double) * 36);
  const GeometricVerificationResult& v = r.verification;
  out->Put<std::uint8_t>(v.verified);
  out->Put<std::int32_t>(static_cast<std::int32_t>(v.status));
  out->Put<std::int32_t>(v.num_matches);
  out->Put<std::int32_t>(v.num_inliers);
  PutMatrix(out, v.fundamental);
  out->PutVector(v.inliers);
  out->Put<std::uint8_t>(v.has_pose);
  PutMatrix(out, v.essential);
  PutMatrix(out, v.rotation);
  out->PutBytes(v.translation.data(), sizeof(double) * 3);
  out->Put(v.pose_initial_cost);
  out->Put(v.pose_final_cost);
  out->Put<std::int32_t>(v.pose_iterations);
  out->Put<std::int32_t>(v.pose_num_cheiral);
  out->Put<std::uint8_t>(v.has_pose_covariance);
  out->PutBytes(v.pose_covariance.data(), sizeof(double) * 25);
  out->PutBytes(v.translation_basis.data(), sizeof(double) * 6);
  out->Put(v.pose_sigma_px);
  out->Put(r.times);
}

DetectionResult GetResult(internal::BinaryReader* in) {
  DetectionResult r;
  const auto status = in->Get<std::int32_t>();
  if (status < 0 || status > static_cast<std::int32_t>(DetectionStatus::kNotQueried)) in->Fail("invalid detection status");
  r.status = static_cast<DetectionStatus>(status);
  r.query = in->Get<FrameId>();
  r.query_id = in->Get<std::int64_t>();
  r.timestamp_s = in->Get<double>();
  r.match = in->Get<std::int64_t>();
  r.match_id = in->Get<std::int64_t>();
  r.candidate = in->Get<std::int64_t>();
  r.score = in->Get<double>();
  r.expected_score = in->Get<double>();
  r.nss = in->Get<double>();
  r.island_first = in->Get<std::int64_t>();
  r.island_last = in->Get<std::int64_t>();
  r.island_score = in->Get<double>();
  r.consistent_entries = in->Get<std::int32_t>();
  r.num_features = in->Get<std::int32_t>();
  r.candidates_verified = in->Get<std::int32_t>();
  r.inlier_flow_px = in->Get<double>();
  r.confirmed_frame = in->Get<std::int64_t>();
  r.localisation_views = in->Get<std::int32_t>();
  r.localisation_metric = in->Get<std::uint8_t>() != 0;
  r.loop_distance = in->Get<double>();
  r.path_offset = in->Get<double>();
  r.has_metric_pose = in->Get<std::uint8_t>() != 0;
  GetMatrix(in, &r.metric_rotation);
  in->GetBytes(r.metric_translation.data(), sizeof(double) * 3);
  in->GetBytes(r.metric_covariance.data(), sizeof(double) * 36);
  GeometricVerificationResult& v = r.verification;
  v.verified = in->Get<std::uint8_t>() != 0;
  const auto vstatus = in->Get<std::int32_t>();
  if (vstatus < 0 || vstatus > static_cast<std::int32_t>(VerificationStatus::kSkipped)) in->Fail("invalid verification status");
  v.status = static_cast<VerificationStatus>(vstatus);
  v.num_matches = in->Get<std::int32_t>();
  v.num_inliers = in->Get<std::int32_t>();
  GetMatrix(in, &v.fundamental);
  v.inliers = in->GetVector<FeatureMatch>();
  v.has_pose = in->Get<std::uint8_t>() != 0;
  GetMatrix(in, &v.essential);
  GetMatrix(in, &v.rotation);
  in->GetBytes(v.translation.data(), sizeof(double) * 3);
  v.pose_initial_cost = in->Get<double>();
  v.pose_final_cost = in->Get<double>();
  v.pose_iterations = in->Get<std::int32_t>();
  v.pose_num_cheiral = in->Get<std::int32_t>();
  v.has_pose_covariance = in->Get<std::uint8_t>() != 0;
  in->GetBytes(v.pose_covariance.data(), sizeof(double) * 25);
  in->GetBytes(v.translation_basis.data(), sizeof(double) * 6);
  v.pose_sigma_px = in->Get<double>();
  r.times = in->Get<StageTimes>();
  return r;
}

// Frame numbers in a result name earlier frames (callers index their frame lists with them), and
// inliers name features of the two frames: anything else is a corrupt file, not a result.
void CheckResult(const DetectionResult& r, FrameId f, const std::vector<double>& timestamps,
                 const std::vector<Features>& frame_features, const std::vector<KeyframeId>& ids,
                 internal::BinaryReader* in) {
  const std::string frame = "result of frame " + std::to_string(f);
  auto earlier = [&](std::int64_t v) { return v >= -1 && v < static_cast<std::int64_t>(f); };
  if (r.query != f || !(r.timestamp_s == timestamps[f])) in->Fail(frame + ": wrong frame or time");
  if (r.query_id != ids[f] || (r.match >= 0 && r.match < static_cast<std::int64_t>(f) && r.match_id != ids[static_cast<std::size_t>(r.match)]) ||
      (r.match < 0 && r.match_id != -1))
    in->Fail(frame + ": keyframe ids differ from the frames'");
  if (r.status == DetectionStatus::kNotQueried && (r.candidate != -1 || r.match != -1))
    in->Fail(frame + ": a keyframe that was not queried names a candidate");
  // A verified match is kept by loops and by the confirmation states (confirm_window).
  const bool verified = r.status == DetectionStatus::kLoop || r.status == DetectionStatus::kPendingConfirmation ||
                        r.status == DetectionStatus::kUnconfirmed;
  if (verified != (r.match >= 0) || !earlier(r.match) || !earlier(r.candidate) || !earlier(r.island_first) ||
      !earlier(r.island_last) || r.island_first > r.island_last || (verified && r.match != r.candidate))
    in->Fail(frame + ": frame numbers out of range");
  if (r.num_features != static_cast<int>(frame_features[f].size())) in->Fail(frame + ": feature count differs from the frame's");
  if (r.status == DetectionStatus::kNoFeatures && r.num_features != 0) in->Fail(frame + ": no_features status for a frame with features");
  const GeometricVerificationResult& v = r.verification;
  const bool skipped = v.num_inliers == -1 && v.inliers.empty();  // verification.method none
  if ((v.num_inliers != static_cast<int>(v.inliers.size()) && !skipped) || (r.candidate < 0 && !v.inliers.empty()))
    in->Fail(frame + ": inconsistent inliers");
  if (r.candidate >= 0) {
    const std::size_t query_features = frame_features[f].size();
    const std::size_t match_features = frame_features[static_cast<std::size_t>(r.candidate)].size();
    for (const FeatureMatch& m : v.inliers)
      if (m.query_index < 0 || static_cast<std::size_t>(m.query_index) >= query_features || m.match_index < 0 ||
          static_cast<std::size_t>(m.match_index) >= match_features)
        in->Fail(frame + ": an inlier names a missing feature");
  }
}

internal::OptionRecord ReadOptionRecord(internal::BinaryReader* in) {
  const auto n = in->Get<std::uint64_t>();
  if (n > 4096) in->Fail("implausible option count");
  internal::OptionRecord record;
  for (std::uint64_t i = 0; i < n; ++i) {
    std::string key = in->GetString();
    std::string value = in->GetString();
    record.emplace_back(std::move(key), std::move(value));
  }
  return record;
}

// What a checkpoint without features keeps of each frame's: every byte of keypoints and
// descriptors, hashed.
std::uint64_t FeatureHash(const Features& f) {
  return DescriptorHash(f, internal::Hash64(f.keypoints.data(), f.keypoints.size() * sizeof(Keypoint)));
}

}  // namespace

bool LoopDetector::CheckpointHasFeatures(const std::string& path) {
  const std::string content = internal::ReadFile(path);
  internal::BinaryReader in = internal::OpenSealedFile(content, path, kCheckpointMagic, kCheckpointVersion, "checkpoint");
  ReadOptionRecord(&in);
  return in.Get<std::uint8_t>() != 0;
}

std::vector<std::pair<std::string, std::string>> LoopDetector::SavedOptions(const std::string& path) {
  const std::string content = internal::ReadFile(path);
  internal::BinaryReader in = internal::OpenSealedFile(content, path, kCheckpointMagic, kCheckpointVersion, "checkpoint");
  return ReadOptionRecord(&in);
}

void LoopDetector::Save(const std::string& path, const CheckpointOptions& checkpoint) const {
  const Impl& d = *impl_;
  internal::BinaryWriter out;
  const internal::OptionRecord record = internal::RecordOptions(d.options, d.extractor.options(), d.intrinsics);
  out.Put<std::uint64_t>(record.size());
  for (const auto& [key, value] : record) {
    out.PutString(key);
    out.PutString(value);
  }
  out.Put<std::uint8_t>(checkpoint.store_features);
  d.index->Serialize(&out);
  out.Put<std::uint64_t>(d.frame_features.size());
  for (std::size_t f = 0; f < d.frame_features.size(); ++f) {
    out.Put(d.timestamps[f]);
    out.Put<std::int64_t>(d.keyframe_ids[f]);
    out.Put<std::int32_t>(d.frame_features[f].image_width);
    out.Put<std::int32_t>(d.frame_features[f].image_height);
    if (checkpoint.store_features) {
      const Features& features = d.frame_features[f];
      out.PutVector(features.keypoints);
      out.Put<std::uint32_t>(static_cast<std::uint32_t>(features.kind));
      out.Put<std::int32_t>(features.width);
      if (features.orb()) {
        out.PutVector(features.descriptors);
      } else if (IsBinary(features.kind)) {
        out.PutVector(features.binary);
      } else {
        out.PutVector(features.floats);
      }
    } else {
      out.Put<std::uint64_t>(d.frame_features[f].size());
      out.Put<std::uint64_t>(FeatureHash(d.frame_features[f]));
    }
    const std::optional<OdometryPose>& odometry = d.odometry[f];
    out.Put<std::uint8_t>(odometry.has_value());
    const OdometryPose pose = odometry.value_or(OdometryPose{});
    out.PutBytes(pose.rotation.coeffs().data(), sizeof(double) * 4);
    out.PutBytes(pose.centre.data(), sizeof(double) * 3);
  }
  // Word and weight arrays apart: BowEntry has padding bytes, which would make files differ.
  std::vector<WordId> words;
  std::vector<double> weights;
  for (const BowEntry& e : d.last.bow.entries) {
    words.push_back(e.word);
    weights.push_back(e.weight);
  }
  out.PutVector(words);
  out.PutVector(weights);
  out.Put(d.window.state());
  {
    std::shared_lock<std::shared_mutex> lock(d.results_mutex);
    out.Put<std::uint64_t>(d.results.size());
    for (const DetectionResult& r : d.results) PutResult(&out, r);
  }
  internal::WriteFileAtomically(path, internal::SealFile(kCheckpointMagic, kCheckpointVersion, out.buffer()));
}

LoopDetector LoopDetector::Load(const std::string& path, std::shared_ptr<const Vocabulary> vocabulary,
                                const LoopDetectorOptions& options, const FeatureExtractorOptions& feature_options,
                                std::optional<CameraIntrinsics> intrinsics, const FeatureSource& features) {
  return Load(path, internal::MakeTreeIndex(std::move(vocabulary), options), options, feature_options, intrinsics, features);
}

LoopDetector LoopDetector::Load(const std::string& path, std::unique_ptr<PlaceIndex> index, const LoopDetectorOptions& options,
                                const FeatureExtractorOptions& feature_options, std::optional<CameraIntrinsics> intrinsics,
                                const FeatureSource& source) {
  const std::string content = internal::ReadFile(path);
  internal::BinaryReader in = internal::OpenSealedFile(content, path, kCheckpointMagic, kCheckpointVersion, "checkpoint");
  LoopDetector detector(std::move(index), options, feature_options, intrinsics);
  Impl& d = *detector.impl_;
  const std::string diff =
      internal::DiffOptions(ReadOptionRecord(&in), internal::RecordOptions(d.options, d.extractor.options(), d.intrinsics));
  if (!diff.empty()) throw FormatError(path + ": checkpoint made with other options (" + diff + ")");
  const std::uint8_t stored = in.Get<std::uint8_t>();
  if (stored > 1) in.Fail("invalid features flag");
  if (!stored && !source)
    throw FormatError(path + ": checkpoint saved without features: loading it needs a FeatureSource that gives them");
  d.index->Deserialize(&in);
  const auto* tree = dynamic_cast<const VocabularyTreeIndex*>(d.index.get());
  const auto frames = in.Get<std::uint64_t>();
  if (frames != d.index->size()) in.Fail("frame count differs from the index's");
  for (std::uint64_t f = 0; f < frames; ++f) {
    d.timestamps.push_back(in.Get<double>());
    if (f > 0 && !(d.timestamps[f] >= d.timestamps[f - 1])) in.Fail("timestamps decrease at frame " + std::to_string(f));
    const auto id = in.Get<std::int64_t>();
    if (id < 0 || !d.frame_of_keyframe.emplace(id, static_cast<FrameId>(f)).second)
      in.Fail("frame " + std::to_string(f) + ": keyframe id " + std::to_string(id) + " is negative or taken");
    d.keyframe_ids.push_back(id);
    const std::int32_t width = in.Get<std::int32_t>();
    const std::int32_t height = in.Get<std::int32_t>();
    Features features;
    if (stored) {
      features.keypoints = in.GetVector<Keypoint>();
      const auto kind = in.Get<std::uint32_t>();
      if (kind > static_cast<std::uint32_t>(DescriptorKind::kLearned)) in.Fail("frame " + std::to_string(f) + ": unknown descriptor kind");
      features.kind = static_cast<DescriptorKind>(kind);
      features.width = in.Get<std::int32_t>();
      if (features.orb() ? features.width != Descriptor256::kBits : features.width <= 0 || features.width > (1 << 16))
        in.Fail("frame " + std::to_string(f) + ": bad descriptor width");
      if (features.orb()) {
        features.descriptors = in.GetVector<Descriptor256>();
      } else if (IsBinary(features.kind)) {
        features.binary = in.GetVector<std::uint8_t>();
      } else {
        features.floats = in.GetVector<float>();
      }
    } else {
      const auto count = in.Get<std::uint64_t>();
      const auto hash = in.Get<std::uint64_t>();
      features = source(static_cast<FrameId>(f));
      if (features.size() != count || FeatureHash(features) != hash)
        throw FormatError(path + ": frame " + std::to_string(f) + ": the features given differ from the saved ones (" +
                          std::to_string(features.size()) + " features given, " + std::to_string(count) +
                          " saved, or another hash): another image or other extraction options");
    }
    features.image_width = width;
    features.image_height = height;
    try {
      internal::ValidateFeatures(features, "frame " + std::to_string(f));
    } catch (const InvalidArgumentError& e) {
      in.Fail(e.what());
    }
    for (std::uint32_t i : d.index->Groups(static_cast<FrameId>(f)).feature_indices)
      if (i >= features.size()) in.Fail("frame " + std::to_string(f) + ": direct index names a missing feature");
    d.frame_features.push_back(std::move(features));
    const bool has_odometry = in.Get<std::uint8_t>() != 0;
    OdometryPose pose;
    in.GetBytes(pose.rotation.coeffs().data(), sizeof(double) * 4);
    in.GetBytes(pose.centre.data(), sizeof(double) * 3);
    if (!internal::IsValidOdometryPose(pose))
      in.Fail("frame " + std::to_string(f) + ": invalid odometry pose");
    d.odometry.push_back(has_odometry ? std::optional<OdometryPose>(pose) : std::nullopt);
  }
  const auto words = in.GetVector<WordId>();
  const auto weights = in.GetVector<double>();
  if (words.size() != weights.size()) in.Fail("previous bag of words is inconsistent");
  for (std::size_t i = 0; i < words.size(); ++i) {
    if (tree && words[i] >= tree->database().vocabulary().num_words()) in.Fail("previous bag of words names an unknown word");
    if (i > 0 && !(words[i] > words[i - 1])) in.Fail("previous bag of words is not sorted");
    d.last.bow.entries.push_back({words[i], weights[i]});
  }
  // hbst scores descriptors, not words (its saved bag is empty): the previous frame is described
  // again against the loaded index (its scores do not depend on when a frame was described).
  if (d.index->method() == IndexMethod::kHbst) {
    if (!d.last.bow.empty()) in.Fail("previous bag of words for an hbst index");
    if (frames > 0) d.last = d.index->DescribeFeatures(d.frame_features.back());
  }
  // The window drives the next detections (entries are incremented): only a state that
  // processing can reach is accepted.
  const auto window = in.Get<TemporalWindow::State>();
  if (window.entries < 0 || static_cast<std::uint64_t>(window.entries) > frames ||
      (window.entries > 0 && (window.last_query >= frames || window.last_first > window.last_last || window.last_last >= frames)))
    in.Fail("invalid temporal window state");
  d.window.set_state(window);
  const auto results = in.Get<std::uint64_t>();
  if (results != frames) in.Fail("result count differs from the frame count");
  for (std::uint64_t f = 0; f < results; ++f) {
    d.results.push_back(GetResult(&in));
    CheckResult(d.results.back(), static_cast<FrameId>(f), d.timestamps, d.frame_features, d.keyframe_ids, &in);
    d.num_loops += d.results.back().status == DetectionStatus::kLoop;
  }
  d.num_postings = d.index->num_entries();
  if (in.remaining() != 0) in.Fail("trailing bytes after the checkpoint");
  return detector;
}

}  // namespace loopdetect
