// loopdetect in a few lines: a vocabulary file + a folder of images in sequence order -> loops.
//   minimal VOCABULARY.ldv IMAGE_FOLDER [FRAME_INTERVAL_S] [FX FY CX CY]
// Only the core library (loopdetect::core): no dataset readers, no config files.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <loopdetect/loop_detector.h>
#include <loopdetect/vocabulary.h>

int main(int argc, char** argv) {
  if (argc != 3 && argc != 4 && argc != 8) {
    std::fprintf(stderr, "usage: %s VOCABULARY.ldv IMAGE_FOLDER [FRAME_INTERVAL_S] [FX FY CX CY]\n", argv[0]);
    return 2;
  }
  try {
    auto vocabulary = std::make_shared<const loopdetect::Vocabulary>(loopdetect::Vocabulary::Load(argv[1]));
    std::vector<std::string> images;
    for (const auto& entry : std::filesystem::directory_iterator(argv[2])) {
      const std::string ext = entry.path().extension().string();
      if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") images.push_back(entry.path().string());
    }
    std::sort(images.begin(), images.end());
    const double interval_s = argc >= 4 ? std::stod(argv[3]) : 0.1;

    loopdetect::LoopDetectorOptions options;  // DLoopDetector's defaults, then the demo's choices
    options.k = 0;
    options.verify_candidates = 50;
    options.verification.min_inliers = 50;
    std::optional<loopdetect::CameraIntrinsics> camera;  // with it, loops carry a relative pose
    if (argc == 8) camera = loopdetect::CameraIntrinsics{std::stod(argv[4]), std::stod(argv[5]), std::stod(argv[6]), std::stod(argv[7])};
    loopdetect::LoopDetector detector(vocabulary, options, {}, camera);
    loopdetect::FeatureExtractor extractor;

    for (std::size_t i = 0; i < images.size(); ++i) {
      const loopdetect::DetectionResult r = detector.Process(extractor.ExtractFromFile(images[i]), i * interval_s);
      if (r.status != loopdetect::DetectionStatus::kLoop) continue;
      std::printf("loop %zu -> %lld  %s -> %s  inliers %d", i, static_cast<long long>(r.match),
                  std::filesystem::path(images[i]).filename().c_str(),
                  std::filesystem::path(images[static_cast<std::size_t>(r.match)]).filename().c_str(), r.verification.num_inliers);
      if (r.verification.has_pose) std::printf("  t = (%.2f, %.2f, %.2f)", r.verification.translation.x(),
                                               r.verification.translation.y(), r.verification.translation.z());
      std::printf("\n");
    }
    std::printf("%zu images, %zu loops\n", images.size(), detector.stats().loops);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "minimal: %s\n", e.what());
    return 1;
  }
  return 0;
}
