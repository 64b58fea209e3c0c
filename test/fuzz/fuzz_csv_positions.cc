// libFuzzer target: CSV / GPS position logs (ReadCsvPositions). The first input byte chooses the
// column layout (delimiter, time / z columns, metric or latitude-longitude, header lines), the
// rest is the file.
#include <cstdint>
#include <string>

#include "loopdetect/pose_formats.h"
#include "test/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  if (size == 0) return 0;
  const std::uint8_t layout = data[0];
  CsvColumns columns;
  static const char kDelimiters[4] = {',', ' ', ';', '\t'};
  columns.delimiter = kDelimiters[layout & 3];
  columns.coordinates = (layout & 4) ? CoordinateKind::kLatLonDegrees : CoordinateKind::kMetric;
  columns.header_lines = (layout >> 3) & 1;
  if (layout & 16) {  // time,x,y[,z]
    columns.time_column = 0;
    columns.x_column = 1;
    columns.y_column = 2;
    columns.z_column = (layout & 32) ? 3 : -1;
  } else {  // x,y[,z]
    columns.time_column = -1;
    columns.x_column = 0;
    columns.y_column = 1;
    columns.z_column = (layout & 32) ? 2 : -1;
  }
  const std::string path = fuzz::WriteInput(data + 1, size - 1, "positions.csv");
  fuzz::ExpectOnlyTypedErrors([&] { (void)ReadCsvPositions(path, columns); });
  return 0;
}
