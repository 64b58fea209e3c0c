// Helpers for tests that read the fixture datasets in test/data/fixtures/ or break copies of them.
#pragma once

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include "loopdetect/dataset.h"
#include "test/test_util.h"
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

namespace loopdetect::test {

inline std::string FixturePath(const std::string& relative) {
  return std::string(LOOPDETECT_TEST_DATA_DIR) + "/fixtures/" + relative;
}

// Options that open the dataset of `type` at `root` (a folder, or the file of a video); every
// other option keeps its default.
inline DatasetOptions ReaderOptions(DatasetType type, const std::string& root) {
  DatasetOptions options;
  options.type = type;
  options.root = root;
  return options;
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void WriteText(const std::string& path, const std::string& content) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << content;
}

// Succeeds when `run` throws exactly an `E` whose message contains every one of `parts`.
template <typename E>
testing::AssertionResult ThrowsWith(const std::function<void()>& run, std::initializer_list<std::string> parts) {
  try {
    run();
  } catch (const E& e) {
    const std::string message = e.what();
    for (const std::string& part : parts) {
      if (message.find(part) == std::string::npos) {
        return testing::AssertionFailure() << "message \"" << message << "\" lacks \"" << part << "\"";
      }
    }
    return testing::AssertionSuccess() << message;
  } catch (const std::exception& e) {
    return testing::AssertionFailure() << "threw another type: " << e.what();
  }
  return testing::AssertionFailure() << "did not throw";
}

// Writes a 32x24 MJPG AVI whose frame k is grey 10 * (k + 1); false when no OpenCV backend can.
inline bool WriteTestVideo(const std::string& path, int num_frames, double fps) {
  cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(32, 24), true);
  if (!writer.isOpened()) return false;
  for (int k = 0; k < num_frames; ++k) writer.write(cv::Mat(24, 32, CV_8UC3, cv::Scalar::all(10 * (k + 1))));
  writer.release();
  return true;
}

// True when some warning contains every one of `parts`.
inline bool HasWarning(const std::vector<std::string>& warnings, std::initializer_list<std::string> parts) {
  for (const std::string& w : warnings) {
    bool all = true;
    for (const std::string& p : parts) all = all && w.find(p) != std::string::npos;
    if (all) return true;
  }
  return false;
}

}  // namespace loopdetect::test
