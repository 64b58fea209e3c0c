#include "loopdetect/loop_detector.h"

#include <gtest/gtest.h>

#include "loopdetect/config.h"
#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

TEST(LoopDetectorOptions, PoseWalkIsOffByDefaultLikeDLoopDetector) {
  const LoopDetectorOptions o;
  EXPECT_EQ(o.pose_walk_steps, 0);
  EXPECT_EQ(o.verify_candidates, 1);
  EXPECT_EQ(o.pose_walk_essential_ransacs, -1);  // the walk's steps use the verification's pose
  EXPECT_FALSE(o.pose_walk_confirm_side);
  EXPECT_FALSE(o.pose_walk_refine_crossing);
  EXPECT_EQ(o.confirm_window, 0);
  EXPECT_NO_THROW(o.Check());
}

TEST(LoopDetectorOptions, OutOfRangePoseWalkValuesAreAllListed) {
  LoopDetectorOptions o;
  o.pose_walk_steps = -1;
  o.pose_walk_cos = 0.0;
  o.pose_walk_essential_ransacs = 65;
  try {
    o.Check();
    FAIL() << "Check accepted bad pose walk options";
  } catch (const InvalidArgumentError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("pose_walk_steps"), std::string::npos) << what;
    EXPECT_NE(what.find("pose_walk_cos"), std::string::npos) << what;
    EXPECT_NE(what.find("pose_walk_essential_ransacs must be in -1..64"), std::string::npos) << what;
  }
}

TEST(LoopDetectorOptions, EveryPoseWalkOptionHasAConfigKey) {
  const RunConfig c = MakeRunConfig({"dataset.root=/data/kitti", "detector.pose_walk_steps=30", "detector.pose_walk_cos=0.5",
                                     "detector.pose_walk_reject=false", "detector.pose_walk_essential_ransacs=0",
                                     "detector.pose_walk_confirm_side=true", "detector.pose_walk_refine_crossing=true"});
  EXPECT_EQ(c.detector.pose_walk_steps, 30);
  EXPECT_DOUBLE_EQ(c.detector.pose_walk_cos, 0.5);
  EXPECT_FALSE(c.detector.pose_walk_reject);
  EXPECT_EQ(c.detector.pose_walk_essential_ransacs, 0);
  EXPECT_TRUE(c.detector.pose_walk_confirm_side);
  EXPECT_TRUE(c.detector.pose_walk_refine_crossing);
  EXPECT_EQ(GetConfigValue(c, "detector.pose_walk_steps"), "30");
  EXPECT_EQ(GetConfigValue(c, "detector.pose_walk_refine_crossing"), "true");
  EXPECT_EQ(GetConfigValue(c, "detector.pose_walk_reject"), "false");
}

TEST(LoopDetectorOptions, ConfirmWindowHasAConfigKeyAndMustNotBeNegative) {
  const RunConfig c = MakeRunConfig({"dataset.root=/data/kitti", "detector.confirm_window=10"});
  EXPECT_EQ(c.detector.confirm_window, 10);
  EXPECT_EQ(GetConfigValue(c, "detector.confirm_window"), "10");
  LoopDetectorOptions o;
  o.confirm_window = -1;
  EXPECT_THROW(o.Check(), InvalidArgumentError);
}

// Options deleted because they showed no gain on renders they were not chosen on (README,
// "Options and the renders they were not chosen on"): a config naming one is refused.
TEST(LoopDetectorOptions, DeletedOptionsAreUnknownKeys) {
  for (const char* key : {"detector.max_neighbour_inlier_ratio=0.6", "detector.max_inlier_flow_px=40",
                          "detector.candidate_selection=least_flow", "detector.pose_walk_min_inlier_fraction=0.25",
                          "detector.pose_walk_max_flow_px=80"})
    EXPECT_THROW(MakeRunConfig({"dataset.root=/data/kitti", key}), ConfigError) << key;
}

}  // namespace
}  // namespace loopdetect
