// OpenCV USAC parameters for every seeded RANSAC of verification (internal). OpenCV 4.6's classic
// RANSAC seeds a local cv::RNG with a constant on every call (cv::setRNGSeed has no effect on it,
// opencv/opencv#24835); the USAC overloads take the seed in UsacParams::randomGeneratorState and,
// with isParallel = false, draw every sample from RNGs they own for that call only: no global or
// thread-local state, so a result is a function of (points, params) alone.
#pragma once

#include <cstdint>

#include <opencv2/calib3d.hpp>

#include "loopdetect/core/random.h"

namespace loopdetect::internal {

// Uniform sampling, MSAC scoring, inner local optimisation; `stream` derives an independent seed
// from `seed` for each estimator (and each restart of one).
inline cv::UsacParams SeededUsacParams(double threshold_px, double confidence, int max_iterations, std::uint64_t seed,
                                       std::uint64_t stream) {
  cv::UsacParams params;
  params.confidence = confidence;
  params.isParallel = false;
  params.maxIterations = max_iterations;
  // randomGeneratorState is an int: fold the 64-bit seed through splitmix into 31 bits.
  params.randomGeneratorState = static_cast<int>(DeriveSeed(seed, stream) >> 33);
  params.sampler = cv::SAMPLING_UNIFORM;
  params.score = cv::SCORE_METHOD_MSAC;
  params.loMethod = cv::LOCAL_OPTIM_INNER_LO;
  params.neighborsSearch = cv::NEIGH_GRID;  // used only by NAPSAC-like samplers
  params.threshold = threshold_px;
  return params;
}

}  // namespace loopdetect::internal
