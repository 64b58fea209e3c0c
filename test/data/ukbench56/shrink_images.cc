// Makes this folder's images from the full-size UKBench sample: each 640x480 photograph halved to
// 320x240 (cv::INTER_AREA, i.e. pixel averaging), re-encoded as baseline JPEG at quality 85.
// Run once from test/data/ukbench56/:
//   g++ -std=c++17 shrink_images.cc $(pkg-config --cflags --libs opencv4) -o /tmp/shrink && /tmp/shrink SRC_DIR
// where SRC_DIR holds ukbench00000.jpg .. ukbench00055.jpg.
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s SRC_DIR\n", argv[0]);
    return 2;
  }
  for (int i = 0; i < 56; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "ukbench%05d.jpg", i);
    const cv::Mat full = cv::imread(std::string(argv[1]) + "/" + name, cv::IMREAD_COLOR);
    if (full.empty()) {
      std::fprintf(stderr, "%s/%s: cannot read\n", argv[1], name);
      return 1;
    }
    cv::Mat half;
    cv::resize(full, half, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
    if (!cv::imwrite(name, half, {cv::IMWRITE_JPEG_QUALITY, 85})) {
      std::fprintf(stderr, "%s: cannot write\n", name);
      return 1;
    }
  }
  return 0;
}
