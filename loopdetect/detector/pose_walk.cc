// The pose walk (LoopDetectorOptions::pose_walk_*): from a verified match, along the old path to
// the old frame that passed the query, reading at each old frame whether its camera is behind,
// ahead of or beside the query camera.
#include <cmath>
#include <cstdint>
#include <optional>
#include <utility>

#include "loopdetect/detector/loop_detector_impl.h"

namespace loopdetect {
namespace {

// The cosine between the query camera's optical axis and the direction to the old camera.
double OldCameraForward(const GeometricVerificationResult& v) { return -(v.rotation.transpose() * v.translation).z(); }

}  // namespace

// One walk from r->candidate: the steps of LoopDetector::Impl::PoseWalk, sharing its state.
class LoopDetector::Impl::PoseWalker {
 public:
  PoseWalker(const LoopDetector::Impl& detector, const IndexedFrame& query, const Features& features, DetectionResult* r)
      : detector_(detector),
        options_(detector.options),
        query_(query),
        features_(features),
        r_(r),
        last_(detector.LastEligibleFrame(r->query, r->timestamp_s)),
        step_(detector.WalkSide(r->verification)),
        frame_(r->candidate),
        frame_inliers_(r->verification.num_inliers) {}

  // False when the loop is rejected.
  bool Run() {
    if (step_ == 0 && options_.pose_walk_confirm_side) StartFromAConfirmedSide();
    if (step_ != 0) {
      WalkToTheCrossing();
      if (!crossed_ && options_.pose_walk_reject) return false;
      const bool refined = crossed_ && options_.pose_walk_refine_crossing && detector_.WalkSide(reading_) == 0 &&
                           RefineTheCrossing();
      AdoptTheWalksEnd(refined);
    }
    r_->inlier_flow_px = internal::MedianInlierFlow(
        r_->verification, features_, detector_.frame_features[static_cast<FrameId>(r_->candidate)], detector_.intrinsics);
    return true;
  }

 private:
  // The old frame at `frame` verified with the walk's options, or nothing (out of range, failed).
  std::optional<GeometricVerificationResult> Verify(std::int64_t frame) {
    if (frame < 0 || frame > last_) return std::nullopt;
    GeometricVerificationResult v =
        detector_.VerifyAgainst(features_, query_.groups, static_cast<FrameId>(frame), PoseMode::kWalkStep);
    ++r_->candidates_verified;
    if (!v.verified) return std::nullopt;
    return v;
  }

  // A reading is wrong when the next old frame in its direction still reads the side before it.
  bool StillReads(const std::optional<GeometricVerificationResult>& neighbour, int side) const {
    return neighbour && !detector_.ReadsNoSide(*neighbour) && detector_.WalkSide(*neighbour) == side;
  }

  // "Beside" is also what a wrong pose reads (see pose_walk_confirm_side): when the next old
  // frame is still behind (or the previous one already ahead), walk from there.
  void StartFromAConfirmedSide() {
    for (const int direction : {1, -1}) {
      auto neighbour = Verify(frame_ + direction);
      if (StillReads(neighbour, direction)) {
        step_ = direction;
        frame_ += direction;
        frame_inliers_ = neighbour->num_inliers;
        reading_ = std::move(*neighbour);
        return;
      }
    }
  }

  // Steps from frame_ in direction step_ until an old frame reads another side (confirmed by the
  // frame after it with pose_walk_confirm_side), a frame fails verification, or the step budget
  // runs out. Leaves frame_ / reading_ on the last frame verified.
  void WalkToTheCrossing() {
    before_ = frame_;
    before_inliers_ = frame_inliers_;
    for (; steps_ < options_.pose_walk_steps && !crossed_; ++steps_) {
      auto next = Verify(frame_ + step_);
      if (!next) break;
      crossed_ = detector_.WalkSide(*next) != step_ && !detector_.ReadsNoSide(*next);
      if (crossed_ && options_.pose_walk_confirm_side) {
        auto after = Verify(frame_ + 2 * step_);
        ++steps_;
        if (StillReads(after, step_)) {  // a wrong pose: the old camera is still on this side
          crossed_ = false;
          frame_ += step_;
          next = std::move(after);
        } else {
          past_crossing_ = std::move(after);
          past_crossing_checked_ = true;
        }
      }
      if (!crossed_) {
        before_ = frame_ + step_;
        before_inliers_ = next->num_inliers;
      }
      frame_ += step_;
      reading_ = std::move(*next);
    }
  }

  // On through the frames that read "beside": the old camera passes the query where it is
  // straight to the side. True when a later frame was taken.
  bool RefineTheCrossing() {
    bool refined = false;
    double best = std::abs(OldCameraForward(reading_));
    for (std::int64_t f = frame_;;) {
      std::optional<GeometricVerificationResult> next;
      if (past_crossing_checked_) {  // the frame that confirmed the crossing is verified already
        next = std::move(past_crossing_);
        past_crossing_checked_ = false;
      } else if (steps_ < options_.pose_walk_steps) {
        next = Verify(f + step_);
        ++steps_;
      }
      if (!next) break;
      f += step_;
      if (!next->has_pose || detector_.ReadsNoSide(*next)) continue;
      if (detector_.WalkSide(*next) != 0) break;
      const double off_side = std::abs(OldCameraForward(*next));
      if (off_side < best) {
        best = off_side;
        frame_ = f;
        reading_ = std::move(*next);
        refined = true;
      }
    }
    return refined;
  }

  // The match becomes the frame the walk ended on (or the one before the crossing when it has
  // more inliers: frames may be metres apart); the first match when the walk did not cross.
  void AdoptTheWalksEnd(bool refined) {
    if (crossed_) {
      if (!refined && before_inliers_ > reading_.num_inliers) frame_ = before_;
    } else {
      frame_ = r_->candidate;  // not rejected: keep the first match
    }
    if (frame_ == r_->candidate) return;
    r_->candidate = frame_;
    // A cheaper walk pose only had to tell sides: the match gets the full pose.
    const bool walk_pose_is_full =
        detector_.walk_verifier.options().pose_essential_ransacs == detector_.verifier.options().pose_essential_ransacs;
    r_->verification = walk_pose_is_full && frame_ != before_
                           ? std::move(reading_)
                           : detector_.VerifyAgainst(features_, query_.groups, static_cast<FrameId>(frame_), PoseMode::kFull);
    r_->score = detector_.index->ScoreAdded(query_, static_cast<FrameId>(frame_));
    r_->nss = r_->expected_score > 0 ? r_->score / r_->expected_score : r_->score;
  }

  const LoopDetector::Impl& detector_;
  const LoopDetectorOptions& options_;
  const IndexedFrame& query_;
  const Features& features_;
  DetectionResult* const r_;
  const std::int64_t last_;  // last old frame the query may match

  int step_;  // +1 while the old camera is behind the query, -1 while ahead, 0: no walk (beside)
  std::int64_t frame_;
  int frame_inliers_;
  // The last reading the walk took (the frame it moved to or refined to; empty until it moves).
  // frame_ may later fall back to before_, whose reading is not kept.
  GeometricVerificationResult reading_;
  bool crossed_ = false;
  // The last frame still on the starting side: at the crossing, the old camera passed the query
  // between it and frame_.
  std::int64_t before_ = -1;
  int before_inliers_ = 0;
  int steps_ = 0;  // old frames verified along the path
  // The frame after the crossing, verified to confirm it (nothing if it failed verification).
  std::optional<GeometricVerificationResult> past_crossing_;
  bool past_crossing_checked_ = false;
};

int LoopDetector::Impl::WalkSide(const GeometricVerificationResult& v) const {
  if (!v.has_pose) return 0;
  const double cz = OldCameraForward(v);
  return cz < -options.pose_walk_cos ? 1 : (cz > options.pose_walk_cos ? -1 : 0);
}

bool LoopDetector::Impl::ReadsNoSide(const GeometricVerificationResult& v) const {
  if (!options.pose_walk_confirm_side) return false;
  // No pose, or one that puts the old camera more than 30 degrees above or below the query (both
  // ride on the road): noise, not a side.
  return !v.has_pose || std::abs((v.rotation.transpose() * v.translation).y()) > 0.5;
}

bool LoopDetector::Impl::PoseWalk(const IndexedFrame& query, const Features& features, DetectionResult* r) const {
  return PoseWalker(*this, query, features, r).Run();
}

}  // namespace loopdetect
