// Pinhole camera intrinsics, as dataset readers provide them and geometric verification uses them.
#pragma once

namespace loopdetect {

struct CameraIntrinsics {
  double fx = 0.0;  // focal length along x, pixels
  double fy = 0.0;  // focal length along y, pixels
  double cx = 0.0;  // principal point column, pixels
  double cy = 0.0;  // principal point row, pixels

  bool valid() const { return fx > 0.0 && fy > 0.0; }
};

}  // namespace loopdetect
