#include "loopdetect/features/image_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string_view>

#include "loopdetect/cv_io/cv_io.h"
#include "loopdetect/errors.h"
#include "loopdetect/features/image_decode.h"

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

unsigned Byte(const std::string& b, std::size_t i) { return static_cast<unsigned char>(b[i]); }

// Walks the chunks of a whole PNG file to IEND.
bool PngReachesEnd(const std::string& b) {
  std::size_t i = 8;
  while (i + 8 <= b.size()) {
    const std::size_t length = (std::size_t{Byte(b, i)} << 24) | (Byte(b, i + 1) << 16) | (Byte(b, i + 2) << 8) | Byte(b, i + 3);
    if (b.compare(i + 4, 4, "IEND") == 0) return true;
    if (length > b.size()) return false;
    i += 12 + length;  // length, type, data, CRC
  }
  return false;
}

// Walks the marker segments of a whole JPEG file from SOI to EOI; after each start of scan the
// entropy-coded data runs to the next marker (0xFF there is followed by 0x00 or a restart
// marker). Segment payloads (an EXIF thumbnail with its own EOI) are skipped, not searched.
bool JpegReachesEnd(const std::string& b) {
  std::size_t i = 2;
  while (i + 1 < b.size()) {
    if (Byte(b, i) != 0xFF) return false;
    const unsigned marker = Byte(b, i + 1);
    if (marker == 0xD9) return true;
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {  // no length
      i += 2;
      continue;
    }
    if (i + 3 >= b.size()) return false;
    const std::size_t length = (Byte(b, i + 2) << 8) | Byte(b, i + 3);
    if (length < 2) return false;
    i += 2 + length;
    if (marker != 0xDA) continue;
    while (i + 1 < b.size()) {
      if (Byte(b, i) == 0xFF) {
        const unsigned next = Byte(b, i + 1);
        if (next != 0x00 && (next < 0xD0 || next > 0xD7)) break;
        i += 2;
      } else {
        ++i;
      }
    }
  }
  return false;
}

// PNG and JPEG files end with a marker: a file cut short lacks it. The last KiB is searched
// first; only when the marker is not there (a truncated file, or data appended after the image:
// motion photos append a video) is the whole file's structure walked.
std::string TruncationProblem(int fd, std::size_t size) {
  std::string head, tail;
  const std::size_t tail_size = std::min(size, kTailBytes);
  bool ok = ReadAt(fd, 0, std::min<std::size_t>(size, 8), &head) &&
            ReadAt(fd, static_cast<off_t>(size - tail_size), tail_size, &tail);
  static const std::string_view kPng("\x89PNG\r\n\x1a\n", 8);
  const bool png = ok && head == kPng;
  const bool jpeg = ok && head.size() >= 3 && Byte(head, 0) == 0xFF && Byte(head, 1) == 0xD8 && Byte(head, 2) == 0xFF;
  bool ends = true;
  if (png) ends = tail.find("IEND") != std::string::npos;
  if (jpeg) ends = tail.find("\xFF\xD9") != std::string::npos;
  std::string whole;
  if (!ends && ReadAt(fd, 0, size, &whole)) ends = png ? PngReachesEnd(whole) : JpegReachesEnd(whole);
  if (ends) return {};
  return png ? "truncated PNG (no IEND chunk at its end)" : "truncated JPEG (no end-of-image marker at its end)";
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
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::string("cannot read the image: ") + std::strerror(errno);
  std::string head;
  const bool read = ReadAt(fd, 0, std::min<std::size_t>(static_cast<std::size_t>(st.st_size), 8), &head);
  std::string problem;
  if (read && DetectImageCodec(head) != ImageCodec::kOther) {
    problem = TruncationProblem(fd, static_cast<std::size_t>(st.st_size));
  } else {
    // Other formats are OpenCV's (the module is loaded only now).
    std::string why;
    if (!CvIoAvailable(&why)) {
      problem = "not a decodable image (not PNG or JPEG, and " + why + ")";
    } else if (!CvIo().have_image_reader(path)) {
      problem = "not a decodable image (unknown or corrupt header)";
    } else {
      problem = TruncationProblem(fd, static_cast<std::size_t>(st.st_size));
    }
  }
  ::close(fd);
  return problem;
}

cv::Mat ReadImageFile(const std::string& path, int flags, const std::string& where) {
  const std::string problem = ImageFileProblem(path);
  if (!problem.empty()) throw IoError(path + ": " + problem + where);
  cv::Mat image;
  std::string error, head;
  {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
      ReadAt(fd, 0, 8, &head);
      ::close(fd);
    }
  }
  const ImageCodec codec = DetectImageCodec(head);
  if (codec != ImageCodec::kOther) {
    const DecodeStatus status = DecodePngOrJpeg(path, codec, flags, &image, &error);
    if (status == DecodeStatus::kDecoded) return image;
    if (status == DecodeStatus::kFailed) throw IoError(path + ": cannot decode image" + where + ": " + error);
  }
  if (!CvIo().imread(path, flags, &image, &error))
    throw IoError(path + ": cannot decode image" + where + (error.empty() ? std::string() : ": " + error));
  return image;
}

}  // namespace loopdetect::internal
