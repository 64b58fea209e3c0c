#include "loopdetect/features/image_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string_view>

#include <opencv2/imgcodecs.hpp>

#include "loopdetect/errors.h"

namespace loopdetect::internal {
namespace {

constexpr std::size_t kTailBytes = 1024;  // trailing bytes searched for the end marker

// Reads up to `size` bytes at `offset`; false on any error.
bool ReadAt(int fd, off_t offset, std::size_t size, std::string* out) {
  out->resize(size);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd, out->data() + done, size - done, offset + static_cast<off_t>(done));
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  out->resize(done);
  return done == size;
}

// PNG and JPEG files end with a marker: a file cut short lacks it. (Trailing bytes after the
// marker, which some writers add, are allowed up to kTailBytes.)
std::string TruncationProblem(const std::string& path, std::size_t size) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return {};  // unreadable: left to the decoder, which names it
  std::string head, tail;
  const std::size_t tail_size = std::min(size, kTailBytes);
  const bool ok = ReadAt(fd, 0, std::min<std::size_t>(size, 8), &head) &&
                  ReadAt(fd, static_cast<off_t>(size - tail_size), tail_size, &tail);
  ::close(fd);
  if (!ok) return {};
  static const std::string_view kPng("\x89PNG\r\n\x1a\n", 8);
  if (head == kPng) {
    return tail.find("IEND") == std::string::npos ? "truncated PNG (no IEND chunk at its end)" : "";
  }
  if (head.size() >= 3 && static_cast<unsigned char>(head[0]) == 0xFF && static_cast<unsigned char>(head[1]) == 0xD8 &&
      static_cast<unsigned char>(head[2]) == 0xFF) {
    // In entropy-coded data every 0xFF is followed by 0x00 or a restart marker: FF D9 is the end.
    return tail.find("\xFF\xD9") == std::string::npos ? "truncated JPEG (no end-of-image marker at its end)" : "";
  }
  return {};
}

}  // namespace

std::string ImageFileProblem(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) return "missing image";
    return std::string("cannot access the image: ") + std::strerror(errno);
  }
  if (!S_ISREG(st.st_mode)) return "not a regular file";
  if (st.st_size == 0) return "empty image file";
  if (!cv::haveImageReader(path)) return "not a decodable image (unknown or corrupt header)";
  return TruncationProblem(path, static_cast<std::size_t>(st.st_size));
}

cv::Mat ReadImageFile(const std::string& path, int flags, const std::string& where) {
  const std::string problem = ImageFileProblem(path);
  if (!problem.empty()) throw IoError(path + ": " + problem + where);
  cv::Mat image;
  try {
    image = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    throw IoError(path + ": cannot decode image" + where + ": " + e.what());
  }
  if (image.empty()) throw IoError(path + ": cannot decode image" + where);
  return image;
}

}  // namespace loopdetect::internal
