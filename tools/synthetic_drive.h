// A synthetic drive for soak and thread tests: frames whose features are landmarks along a
// route, as a camera moving sideways past them sees them (consecutive frames share most
// landmarks, each shifted a little to the left), and a route that now and then drives an
// earlier stretch again, so that the detector finds loops there. Deterministic in (options,
// frame), header-only (used by `loopdetect bench soak` and the tests).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "loopdetect/core/random.h"
#include "loopdetect/features.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect::cli {

struct SyntheticDriveOptions {
  int features_per_frame = 200;
  // New landmarks per frame: consecutive frames share features_per_frame - this.
  int landmarks_per_frame = 20;
  // Every revisit_every frames the route drives revisit_length frames of an earlier stretch.
  int revisit_every = 1000;
  int revisit_length = 60;
  // A revisit starts at least this many positions behind the newest one.
  int min_revisit_age = 200;
  int width = 640;
  int height = 480;
  std::uint64_t seed = 1;
};

class SyntheticDrive {
 public:
  SyntheticDrive(const Vocabulary& vocabulary, const SyntheticDriveOptions& options) : vocabulary_(vocabulary), o_(options) {}

  double Timestamp(std::size_t frame) const { return 0.1 * static_cast<double>(frame); }

  // True when frame `frame` drives an earlier stretch again.
  bool IsRevisit(std::size_t frame) const {
    const std::size_t cycle = frame / Every(), within = frame % Every();
    return HasRevisit(cycle) && within < Length();
  }

  // Position along the route (in frames of new territory) that frame `frame` shows.
  std::uint64_t Position(std::size_t frame) const {
    if (!IsRevisit(frame)) return NewPositions(frame);
    const std::size_t cycle = frame / Every(), within = frame % Every();
    const std::uint64_t newest = NewPositions(cycle * Every());  // >= Length() + Age() (HasRevisit)
    internal::Random rng(internal::DeriveSeed(o_.seed, cycle));
    return rng.Below(std::max<std::uint64_t>(1, newest - Length() - Age())) + within;
  }

  Features Frame(std::size_t frame) const {
    const std::uint64_t position = Position(frame);
    const bool revisit = IsRevisit(frame);
    const auto f = static_cast<std::uint64_t>(o_.features_per_frame);
    const auto step = static_cast<std::uint64_t>(o_.landmarks_per_frame);
    const float margin = 20.f;
    const float span = static_cast<float>(o_.width) - 2 * margin;
    Features out;
    out.image_width = o_.width;
    out.image_height = o_.height;
    out.keypoints.reserve(f);
    out.descriptors.reserve(f);
    internal::Random noise(internal::DeriveSeed(o_.seed ^ 0x5eed, frame));
    for (std::uint64_t k = 0; k < f; ++k) {
      const std::uint64_t landmark = position * step + k;
      internal::Random place(internal::DeriveSeed(o_.seed, landmark));
      const auto word = static_cast<WordId>(place.Below(vocabulary_.num_words()));
      const float y = margin + static_cast<float>(place.Uniform()) * (static_cast<float>(o_.height) - 2 * margin);
      // Landmarks lie 4-44 m away; a revisit passes 0.5 m to the side of the first drive, so
      // that the two views differ by a parallax (a 400 px focal length) that fits one
      // fundamental matrix (identical views would make it degenerate).
      const float depth = 4.f + 40.f * static_cast<float>(place.Uniform());
      const float parallax = revisit ? 400.f * 0.5f / depth : 0.f;
      Descriptor256 d = vocabulary_.node_descriptor(vocabulary_.node_of_word(word));
      for (int flip = 0; flip < 3; ++flip) {  // observation noise: a few bits
        const int bit = static_cast<int>(noise.Below(256));
        d.words[static_cast<std::size_t>(bit >> 6)] ^= std::uint64_t{1} << (bit & 63);
      }
      Keypoint kp;
      kp.x = margin + span * static_cast<float>(k) / static_cast<float>(f) + parallax +
             static_cast<float>(noise.Uniform() - 0.5) * 0.6f;
      kp.y = y + static_cast<float>(noise.Uniform() - 0.5) * 0.6f;
      kp.size = 31.f;
      kp.response = 1.f;
      out.keypoints.push_back(kp);
      out.descriptors.push_back(d);
    }
    return out;
  }

 private:
  std::size_t Every() const { return static_cast<std::size_t>(std::max(1, o_.revisit_every)); }
  std::size_t Length() const { return static_cast<std::size_t>(std::clamp(o_.revisit_length, 0, o_.revisit_every - 1)); }
  std::size_t Age() const { return static_cast<std::size_t>(std::max(0, o_.min_revisit_age)); }
  // Cycle c (frames c * Every() ...) starts with a revisit once the route is long enough for one:
  // c * (Every() - Length()) is a lower bound of the new positions before it.
  bool HasRevisit(std::size_t c) const { return c >= 1 && c * (Every() - Length()) >= Length() + Age(); }
  // New-territory frames before `frame`: every frame but the revisits.
  std::uint64_t NewPositions(std::size_t frame) const {
    const std::size_t cycle = frame / Every(), within = frame % Every();
    std::uint64_t revisits = 0;
    for (std::size_t c = 1; c <= cycle; ++c)
      if (HasRevisit(c)) revisits += c == cycle ? std::min(within, Length()) : Length();
    return frame - revisits;
  }

  const Vocabulary& vocabulary_;
  SyntheticDriveOptions o_;
};

}  // namespace loopdetect::cli
