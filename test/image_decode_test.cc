// The libpng / libjpeg decoder (loopdetect/features/image_decode.h) against its oracle,
// cv::imread, which this test binary links directly: same type, size and every pixel, on the
// shipped images and on PNG variants written here (bit depths, palette, alpha, interlacing).
#include <png.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "loopdetect/core/random.h"
#include "loopdetect/errors.h"
#include "loopdetect/features/image_decode.h"
#include "loopdetect/features/image_file.h"
#include "test/cli_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

constexpr int kFlags[] = {cv::IMREAD_UNCHANGED, cv::IMREAD_GRAYSCALE, cv::IMREAD_COLOR};

// Empty when `path` decodes to the same Mat through both; else what differs.
std::string CompareWithImread(const std::string& path, int flags) {
  const cv::Mat expected = cv::imread(path, flags);
  if (expected.empty()) return "cv::imread cannot decode it";
  const cv::Mat got = internal::ReadImageFile(path, flags);
  if (got.type() != expected.type()) return "type " + std::to_string(got.type()) + " vs " + std::to_string(expected.type());
  if (got.size() != expected.size()) return "size differs";
  const double diff = cv::norm(got, expected, cv::NORM_INF);
  if (diff != 0.0) return "pixels differ by up to " + std::to_string(diff);
  return {};
}

// The decoder itself, not the fall-back to OpenCV: the comparison above would pass either way.
bool DecodedHere(const std::string& path, int flags) {
  std::ifstream in(path, std::ios::binary);
  std::string head(8, '\0');
  in.read(head.data(), 8);
  cv::Mat image;
  std::string error;
  return internal::DecodePngOrJpeg(path, internal::DetectImageCodec(head), flags, &image, &error) ==
         internal::DecodeStatus::kDecoded;
}

TEST(ImageDecode, ShippedImagesDecodeAsWithImread) {
  std::vector<std::string> paths;
  for (const std::string& root : {std::string(LOOPDETECT_TEST_DATA_DIR), std::string(LOOPDETECT_SOURCE_DIR) + "/data"}) {
    for (const auto& entry : std::filesystem::recursive_directory_iterator(root)) {
      const std::string ext = entry.path().extension().string();
      // retrieval_layouts/ holds empty files in the layouts of the retrieval benchmarks (names only).
      if (entry.path().string().find("/retrieval_layouts/") != std::string::npos) continue;
      if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") paths.push_back(entry.path().string());
    }
  }
  std::sort(paths.begin(), paths.end());
  // Every 20th KITTI demo frame: the same encoder wrote all 413.
  std::vector<std::string> chosen;
  int demo = 0;
  for (const std::string& p : paths) {
    if (p.find("kitti_demo") == std::string::npos || demo++ % 20 == 0) chosen.push_back(p);
  }
  ASSERT_GT(chosen.size(), 90u);
  int png = 0, jpeg = 0;
  for (const std::string& p : chosen) {
    (p.find(".png") != std::string::npos ? png : jpeg)++;
    for (int flags : kFlags) {
      EXPECT_EQ(CompareWithImread(p, flags), "") << p << " flags " << flags;
      EXPECT_TRUE(DecodedHere(p, flags)) << p << " flags " << flags;
    }
  }
  EXPECT_GT(png, 20);
  EXPECT_GT(jpeg, 50);
}

cv::Mat RandomImage(int rows, int cols, int type, std::uint64_t seed) {
  cv::Mat m(rows, cols, type);
  internal::Random rng(seed);
  const std::size_t bytes = m.total() * m.elemSize();
  for (std::size_t i = 0; i < bytes; ++i) m.data[i] = static_cast<uchar>(rng.Next());
  return m;
}

TEST(ImageDecode, OpenCvWrittenPngAndJpegDecodeAsWithImread) {
  test::TempDir dir;
  int k = 0;
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4}) {
    const std::string path = dir.file("t" + std::to_string(k++) + ".png");
    ASSERT_TRUE(cv::imwrite(path, RandomImage(37, 53, type, 10 + k)));
    for (int flags : kFlags) {
      EXPECT_EQ(CompareWithImread(path, flags), "") << "type " << type << " flags " << flags;
      EXPECT_TRUE(DecodedHere(path, flags));
    }
  }
  // Smooth content so that the JPEG has structure (chroma subsampling, fancy upsampling).
  for (int type : {CV_8UC1, CV_8UC3}) {
    cv::Mat smooth(64, 80, type);
    for (int y = 0; y < smooth.rows; ++y)
      for (int x = 0; x < smooth.cols * smooth.channels(); ++x) smooth.ptr<uchar>(y)[x] = static_cast<uchar>((x * 3 + y * 5 + (x * y) % 17) & 255);
    for (int quality : {50, 95}) {
      const std::string path = dir.file("t" + std::to_string(k++) + ".jpg");
      ASSERT_TRUE(cv::imwrite(path, smooth, {cv::IMWRITE_JPEG_QUALITY, quality}));
      for (int flags : kFlags) {
        EXPECT_EQ(CompareWithImread(path, flags), "") << "type " << type << " quality " << quality << " flags " << flags;
        EXPECT_TRUE(DecodedHere(path, flags));
      }
    }
  }
}

// PNG kinds cv::imwrite does not write, written with libpng: palette (with and without tRNS),
// grey + alpha, 1/2/4-bit grey, grey with tRNS, Adam7 interlacing, 16-bit grey + alpha.
void WritePng(const std::string& path, int width, int height, int bit_depth, int color_type, bool interlaced,
              const std::vector<png_color>& palette, const std::vector<png_byte>& trans, const std::vector<png_byte>& data) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    FAIL() << "libpng error";
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, width, height, bit_depth, color_type, interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (!palette.empty()) png_set_PLTE(png, info, palette.data(), static_cast<int>(palette.size()));
  if (!trans.empty()) {
    png_color_16 grey_trans{};
    grey_trans.gray = 3;
    png_set_tRNS(png, info, color_type == PNG_COLOR_TYPE_PALETTE ? trans.data() : nullptr, static_cast<int>(trans.size()),
                 color_type == PNG_COLOR_TYPE_PALETTE ? nullptr : &grey_trans);
  }
  png_write_info(png, info);
  const std::size_t row_bytes = data.size() / static_cast<std::size_t>(height);
  std::vector<png_bytep> rows;
  for (int y = 0; y < height; ++y) rows.push_back(const_cast<png_bytep>(data.data()) + row_bytes * static_cast<std::size_t>(y));
  png_write_image(png, rows.data());
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
}

std::vector<png_byte> RandomBytes(std::size_t n, std::uint64_t seed) {
  internal::Random rng(seed);
  std::vector<png_byte> b(n);
  for (auto& x : b) x = static_cast<png_byte>(rng.Next());
  return b;
}

TEST(ImageDecode, PngVariantsDecodeAsWithImread) {
  test::TempDir dir;
  const int w = 31, h = 19;
  std::vector<png_color> palette;
  for (int i = 0; i < 16; ++i) palette.push_back({static_cast<png_byte>(i * 16), static_cast<png_byte>(255 - i * 9), static_cast<png_byte>(i * i)});
  std::vector<png_byte> indices = RandomBytes(static_cast<std::size_t>(w * h), 1);
  for (auto& i : indices) i %= 16;
  struct Case {
    std::string name;
    int bit_depth, color_type;
    bool interlaced;
    std::vector<png_color> palette;
    std::vector<png_byte> trans, data;
  };
  std::vector<Case> cases = {
      {"palette", 8, PNG_COLOR_TYPE_PALETTE, false, palette, {}, indices},
      {"palette_trns", 8, PNG_COLOR_TYPE_PALETTE, false, palette, {0, 128, 255, 7}, indices},
      {"grey_alpha", 8, PNG_COLOR_TYPE_GRAY_ALPHA, false, {}, {}, RandomBytes(static_cast<std::size_t>(w * h * 2), 2)},
      {"grey_alpha16", 16, PNG_COLOR_TYPE_GRAY_ALPHA, false, {}, {}, RandomBytes(static_cast<std::size_t>(w * h * 4), 3)},
      {"grey1", 1, PNG_COLOR_TYPE_GRAY, false, {}, {}, RandomBytes(static_cast<std::size_t>((w + 7) / 8 * h), 4)},
      {"grey2", 2, PNG_COLOR_TYPE_GRAY, false, {}, {}, RandomBytes(static_cast<std::size_t>((w * 2 + 7) / 8 * h), 5)},
      {"grey4_trns", 4, PNG_COLOR_TYPE_GRAY, false, {}, {0}, RandomBytes(static_cast<std::size_t>((w * 4 + 7) / 8 * h), 6)},
      {"rgb_interlaced", 8, PNG_COLOR_TYPE_RGB, true, {}, {}, RandomBytes(static_cast<std::size_t>(w * h * 3), 7)},
      {"rgba16_interlaced", 16, PNG_COLOR_TYPE_RGB_ALPHA, true, {}, {}, RandomBytes(static_cast<std::size_t>(w * h * 8), 8)},
  };
  for (const Case& c : cases) {
    const std::string path = dir.file(c.name + ".png");
    WritePng(path, w, h, c.bit_depth, c.color_type, c.interlaced, c.palette, c.trans, c.data);
    for (int flags : kFlags) {
      EXPECT_EQ(CompareWithImread(path, flags), "") << c.name << " flags " << flags;
      EXPECT_TRUE(DecodedHere(path, flags)) << c.name << " flags " << flags;
    }
  }
}

// A JPEG with EXIF orientation 6 (rotate 90 degrees): cv::imread rotates it unless
// IMREAD_UNCHANGED; the decoder leaves those to OpenCV, so the pixels still agree.
TEST(ImageDecode, ExifOrientationFallsBackToOpenCv) {
  test::TempDir dir;
  std::vector<uchar> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", RandomImage(24, 40, CV_8UC3, 9), jpeg));
  // APP1: "Exif\0\0", little-endian TIFF header, IFD0 with one entry: orientation (SHORT) = 6.
  const unsigned char app1_payload[] = {'E', 'x', 'i', 'f', 0, 0, 'I', 'I', 42, 0, 8, 0, 0, 0, 1, 0,
                                        0x12, 0x01, 3, 0, 1, 0, 0, 0, 6, 0, 0, 0, 0, 0, 0, 0};
  std::vector<uchar> out(jpeg.begin(), jpeg.begin() + 2);  // SOI
  const std::size_t length = sizeof(app1_payload) + 2;
  out.insert(out.end(), {0xFF, 0xE1, static_cast<uchar>(length >> 8), static_cast<uchar>(length & 255)});
  out.insert(out.end(), app1_payload, app1_payload + sizeof(app1_payload));
  out.insert(out.end(), jpeg.begin() + 2, jpeg.end());
  const std::string path = dir.file("rotated.jpg");
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size()));
  ASSERT_EQ(cv::imread(path, cv::IMREAD_GRAYSCALE).size(), cv::Size(24, 40));  // the oracle rotates
  for (int flags : kFlags) EXPECT_EQ(CompareWithImread(path, flags), "") << "flags " << flags;
  EXPECT_TRUE(DecodedHere(path, cv::IMREAD_UNCHANGED));
  EXPECT_FALSE(DecodedHere(path, cv::IMREAD_GRAYSCALE));
}

TEST(ImageDecode, CorruptDataAfterAValidHeaderIsAnIoErrorNamingTheFile) {
  test::TempDir dir;
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", RandomImage(30, 30, CV_8UC1, 3), png));
  // Flip bytes inside the IDAT data (the IEND chunk stays, so the truncation check passes).
  for (std::size_t i = 60; i < 80; ++i) png[i] ^= 0x5A;
  const std::string path = dir.file("corrupt_idat.png");
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  try {
    internal::ReadImageFile(path, cv::IMREAD_GRAYSCALE, " (dataset frame 4)");
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": cannot decode image (dataset frame 4): ", 0), 0u) << e.what();
  }
}

TEST(ImageDecode, EncodedPngDecodesToTheSamePixels) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4}) {
    const cv::Mat image = RandomImage(23, 41, type, 20 + type);
    const std::string bytes = internal::EncodePng(image);
    const cv::Mat back = cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(back.type(), type);
    EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0) << type;
  }
  EXPECT_THROW(internal::EncodePng(cv::Mat(4, 4, CV_32FC1)), InvalidArgumentError);
}

// The point of it all: the CLI does not load OpenCV's imgcodecs / videoio at start (ld.so
// lists what it would load, as ldd does).
TEST(ImageDecode, CliLoadsNoOpenCvCodecsAtStart) {
  const test::Outcome o = test::RunCli("--version", "LD_TRACE_LOADED_OBJECTS=1");
  ASSERT_NE(o.output.find("libopencv_core"), std::string::npos) << o.output;
  EXPECT_EQ(o.output.find("libopencv_imgcodecs"), std::string::npos) << o.output;
  EXPECT_EQ(o.output.find("libopencv_videoio"), std::string::npos) << o.output;
}

}  // namespace
}  // namespace loopdetect
