#include "loopdetect/dataset/geodetic.h"

#include <cmath>

namespace loopdetect::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSemiMajorAxisM = 6378137.0;             // WGS84 a
constexpr double kFlattening = 1.0 / 298.257223563;       // WGS84 f
constexpr double kEccentricitySq = kFlattening * (2.0 - kFlattening);

double Radians(double degrees) { return degrees * kPi / 180.0; }

}  // namespace

Eigen::Vector3d GeodeticToEcef(double latitude_deg, double longitude_deg, double altitude_m) {
  const double lat = Radians(latitude_deg), lon = Radians(longitude_deg);
  const double sin_lat = std::sin(lat);
  const double n = kSemiMajorAxisM / std::sqrt(1.0 - kEccentricitySq * sin_lat * sin_lat);
  return {(n + altitude_m) * std::cos(lat) * std::cos(lon), (n + altitude_m) * std::cos(lat) * std::sin(lon),
          (n * (1.0 - kEccentricitySq) + altitude_m) * sin_lat};
}

LocalTangentPlane::LocalTangentPlane(double latitude_deg, double longitude_deg, double altitude_m)
    : origin_ecef_(GeodeticToEcef(latitude_deg, longitude_deg, altitude_m)) {
  const double lat = Radians(latitude_deg), lon = Radians(longitude_deg);
  const double sl = std::sin(lat), cl = std::cos(lat), so = std::sin(lon), co = std::cos(lon);
  ecef_to_enu_ << -so, co, 0.0,  //
      -sl * co, -sl * so, cl,    //
      cl * co, cl * so, sl;
}

Eigen::Vector3d LocalTangentPlane::ToEnu(double latitude_deg, double longitude_deg, double altitude_m) const {
  return ecef_to_enu_ * (GeodeticToEcef(latitude_deg, longitude_deg, altitude_m) - origin_ecef_);
}

}  // namespace loopdetect::internal
