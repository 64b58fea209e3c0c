// A SLAM front end's view: its own ORB (cv::KeyPoint + cv::Mat), keyframes with its own ids,
// loops with relative poses and their uncertainty, the database saved and reloaded mid-way.
//   orbslam_keyframes VOCABULARY.ldv IMAGE_FOLDER FX FY CX CY [WORK_DIR]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include <loopdetect/loop_detector.h>
#include <loopdetect/opencv_adapters.h>

int main(int argc, char** argv) {
  if (argc != 7 && argc != 8) {
    std::fprintf(stderr, "usage: %s VOCABULARY.ldv IMAGE_FOLDER FX FY CX CY [WORK_DIR]\n", argv[0]);
    return 2;
  }
  try {
    namespace ld = loopdetect;
    auto vocabulary = std::make_shared<const ld::Vocabulary>(ld::Vocabulary::Load(argv[1]));
    std::vector<std::string> images;
    for (const auto& entry : std::filesystem::directory_iterator(argv[2])) images.push_back(entry.path().string());
    std::sort(images.begin(), images.end());
    const ld::CameraIntrinsics camera{std::stod(argv[3]), std::stod(argv[4]), std::stod(argv[5]), std::stod(argv[6])};
    const std::string database = std::string(argc == 8 ? argv[7] : ".") + "/keyframes.ldck";

    ld::LoopDetectorOptions options;
    options.k = 0;
    options.verify_candidates = 50;
    options.verification.min_inliers = 50;
    options.dislocal_frames = 20;  // keyframes, not times: the last 20 are never candidates
    auto detector = std::make_unique<ld::LoopDetector>(vocabulary, options, ld::FeatureExtractorOptions{}, camera);
    cv::Ptr<cv::ORB> orb = cv::ORB::create(1000);

    for (std::size_t i = 0; i < images.size(); ++i) {
      const cv::Mat image = cv::imread(images[i], cv::IMREAD_GRAYSCALE);
      if (image.empty()) continue;
      std::vector<cv::KeyPoint> keypoints;
      cv::Mat descriptors;
      orb->detectAndCompute(image, cv::noArray(), keypoints, descriptors);
      ld::Features features = ld::FeaturesFromOpenCv(keypoints, descriptors, image.size());
      const double time_s = 0.1 * static_cast<double>(i);
      if (i % 2 == 1) {  // not a keyframe: ask whether the camera is somewhere known, add nothing
        const ld::DetectionResult r = detector->Query(features, time_s);
        if (r.status == ld::DetectionStatus::kLoop) std::printf("frame %zu relocalised at keyframe %lld\n", i, static_cast<long long>(r.match_id));
        continue;
      }
      const ld::KeyframeId id = 5000 + static_cast<ld::KeyframeId>(i);  // the SLAM system's own ids
      const ld::DetectionResult r = detector->ProcessKeyframe(id, std::move(features), time_s);
      if (r.status == ld::DetectionStatus::kLoop && r.verification.has_pose) {
        const ld::GeometricVerificationResult& v = r.verification;  // X_match = R X_query + s t
        const double angle = Eigen::AngleAxisd(v.rotation).angle() * 180.0 / M_PI;
        const double sigma_deg = std::sqrt(v.pose_covariance.topLeftCorner<3, 3>().trace()) * 180.0 / M_PI;
        std::printf("loop keyframe %lld -> %lld: %d inliers, rotation %.1f deg (+- %.2f), t = (%.2f, %.2f, %.2f)\n",
                    static_cast<long long>(id), static_cast<long long>(r.match_id), v.num_inliers, angle, sigma_deg,
                    v.translation.x(), v.translation.y(), v.translation.z());
      }
      if (i == images.size() / 2) {  // save the database, drop the detector, reload, continue
        detector->Save(database);
        detector = std::make_unique<ld::LoopDetector>(
            ld::LoopDetector::Load(database, vocabulary, options, ld::FeatureExtractorOptions{}, camera));
        std::printf("reloaded %zu keyframes from %s\n", detector->num_frames(), database.c_str());
      }
    }
    std::printf("%zu keyframes, %zu loops\n", detector->num_frames(), detector->stats().loops);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "orbslam_keyframes: %s\n", e.what());
    return 1;
  }
  return 0;
}
