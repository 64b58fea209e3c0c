#include "tools/feature_cache.h"

#include <cstdio>
#include <filesystem>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/checksum.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/errors.h"

namespace loopdetect::cli {
namespace {

const char kFeatureCacheMagic[8] = {'L', 'D', 'F', 'E', 'A', 'T', '\r', '\n'};
constexpr std::uint32_t kFeatureCacheVersion = 1;

std::string PathFor(const std::string& dir, const std::string& key) { return dir + "/features_" + key + ".ldf"; }

}  // namespace

std::string FeatureCacheKey(const Dataset& dataset, const FeatureExtractorOptions& o) {
  std::string text = "v1|";
  for (const Frame& f : dataset.frames()) text += std::filesystem::absolute(f.image_path).string() + "|";
  char options[256];
  std::snprintf(options, sizeof(options), "%d %.9g %d %d %d %d %d %d %.9g %d", o.num_features, o.scale_factor, o.num_levels,
                o.fast_threshold, o.edge_threshold, o.patch_size, static_cast<int>(o.score), o.clahe ? 1 : 0,
                o.clahe_clip_limit, o.clahe_tiles);
  text += options;
  text += dataset.options().grayscale ? "|grey" : "|as-stored";
  char key[17];
  std::snprintf(key, sizeof(key), "%016llx", static_cast<unsigned long long>(internal::Hash64(text.data(), text.size())));
  return key;
}

std::optional<std::vector<Features>> LoadCachedFeatures(const std::string& cache_dir, const std::string& key,
                                                        std::size_t expected_frames) {
  const std::string path = PathFor(cache_dir, key);
  if (!std::filesystem::exists(path)) return std::nullopt;
  try {
    const std::string content = internal::ReadFile(path);
    internal::BinaryReader in = internal::OpenSealedFile(content, path, kFeatureCacheMagic, kFeatureCacheVersion, "feature cache");
    const auto frames = in.Get<std::uint64_t>();
    if (frames != expected_frames) return std::nullopt;
    std::vector<Features> features(frames);
    for (Features& f : features) {
      f.image_width = in.Get<std::int32_t>();
      f.image_height = in.Get<std::int32_t>();
      f.keypoints = in.GetVector<Keypoint>();
      f.descriptors = in.GetVector<Descriptor256>();
      if (f.keypoints.size() != f.descriptors.size()) in.Fail("keypoints and descriptors differ in number");
    }
    return features;
  } catch (const Error&) {
    return std::nullopt;  // a damaged cache file is only a cache miss
  }
}

void SaveCachedFeatures(const std::string& cache_dir, const std::string& key, const std::vector<Features>& features) {
  std::filesystem::create_directories(cache_dir);
  internal::BinaryWriter out;
  out.Put<std::uint64_t>(features.size());
  for (const Features& f : features) {
    out.Put<std::int32_t>(f.image_width);
    out.Put<std::int32_t>(f.image_height);
    out.PutVector(f.keypoints);
    out.PutVector(f.descriptors);
  }
  internal::WriteFileAtomically(PathFor(cache_dir, key), internal::SealFile(kFeatureCacheMagic, kFeatureCacheVersion, out.buffer()));
}

}  // namespace loopdetect::cli
