// The options a detector was made with, as "key=value" pairs (the config's YAML keys), so that a
// checkpoint can say what made it and refuse other options.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "loopdetect/loop_detector.h"

namespace loopdetect::internal {

using OptionRecord = std::vector<std::pair<std::string, std::string>>;

// Every option that can change a decision or a reported number: the detector's, its
// verification's (not num_threads: results do not depend on it), the feature extractor's
// (Process(image) extracts with them) and the intrinsics. Reals are written exactly (ExactDecimal).
OptionRecord RecordOptions(const LoopDetectorOptions& options, const FeatureExtractorOptions& features,
                           const std::optional<CameraIntrinsics>& intrinsics);

// The verification part alone, as one string (the replay cache's key).
std::string VerificationKey(const GeometricVerificationOptions& options);

// "" when equal, else "key: saved A, given B; ..." for every field that differs (also fields
// present in one record only).
std::string DiffOptions(const OptionRecord& saved, const OptionRecord& given);

}  // namespace loopdetect::internal
