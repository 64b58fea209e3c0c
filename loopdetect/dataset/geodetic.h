// WGS84 latitude / longitude to local east-north-up metres, for GPS logs used as ground truth.
#pragma once

#include <Eigen/Core>

namespace loopdetect::internal {

// Earth-centred, earth-fixed coordinates (metres) of a WGS84 point.
Eigen::Vector3d GeodeticToEcef(double latitude_deg, double longitude_deg, double altitude_m);

// East-north-up frame tangent to the ellipsoid at a reference point. Exact (no flat-earth
// approximation), so distances between nearby fixes are right to well below a centimetre.
class LocalTangentPlane {
 public:
  LocalTangentPlane(double latitude_deg, double longitude_deg, double altitude_m);

  // (east, north, up) in metres of a point relative to the reference.
  Eigen::Vector3d ToEnu(double latitude_deg, double longitude_deg, double altitude_m) const;

 private:
  Eigen::Vector3d origin_ecef_;
  Eigen::Matrix3d ecef_to_enu_;
};

}  // namespace loopdetect::internal
