#include "loopdetect/features/image_decode.h"

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>
#include <png.h>

#include <opencv2/imgcodecs.hpp>  // the IMREAD_* flag values only (no library symbol is used)

#include "loopdetect/errors.h"

namespace loopdetect::internal {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// Channels and depth cv::imread gives for `flags`, with `unchanged_channels` / `sixteen_bit`
// what the file holds (IMREAD_UNCHANGED keeps them). -1 for flags not reproduced here.
int OutputType(int flags, int unchanged_channels, bool sixteen_bit) {
  if (flags == cv::IMREAD_UNCHANGED) return CV_MAKETYPE(sixteen_bit ? CV_16U : CV_8U, unchanged_channels);
  if (flags == cv::IMREAD_GRAYSCALE) return CV_8UC1;
  if (flags == cv::IMREAD_COLOR) return CV_8UC3;
  return -1;
}

// --- PNG ------------------------------------------------------------------------------------

// Everything the setjmp function changes lives here, outside its frame: after a longjmp, its own
// non-volatile locals changed since setjmp would be indeterminate.
struct PngState {
  std::FILE* file = nullptr;
  int flags = 0;
  cv::Mat* image = nullptr;
  std::vector<png_bytep> rows;
  std::string error;
  bool has_exif = false;
};

// The error pointer is the std::string that gets the message.
void PngError(png_structp png, png_const_charp message) {
  *static_cast<std::string*>(png_get_error_ptr(png)) = message ? message : "libpng error";
  png_longjmp(png, 1);
}
void PngWarning(png_structp, png_const_charp) {}  // the library does not print

// The transforms cv::imread (OpenCV 4's PNG decoder) asks libpng for, for the output type it
// picks; returns false on a libpng error (state->error set) or a flag value not reproduced.
bool DecodePngStream(PngState* state) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state->error, &PngError, &PngWarning);
  if (!png) {
    state->error = "cannot create the libpng reader";
    return false;
  }
  png_infop info = png_create_info_struct(png);
  png_infop end_info = png_create_info_struct(png);
  if (!info || !end_info) {
    png_destroy_read_struct(&png, &info, &end_info);
    state->error = "cannot create the libpng reader";
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, &end_info);
    return false;
  }
  png_init_io(png, state->file);
  png_read_info(png, info);
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, color_type = 0;
  png_get_IHDR(png, info, &width, &height, &bit_depth, &color_type, nullptr, nullptr, nullptr);
  int channels = 1;
  if (color_type == PNG_COLOR_TYPE_RGB || color_type == PNG_COLOR_TYPE_PALETTE) {
    channels = png_get_valid(png, info, PNG_INFO_tRNS) ? 4 : 3;
  } else if (color_type == PNG_COLOR_TYPE_GRAY_ALPHA || color_type == PNG_COLOR_TYPE_RGB_ALPHA) {
    channels = 4;
  }
  const int type = OutputType(state->flags, channels, bit_depth == 16);
  if (type < 0) {
    png_destroy_read_struct(&png, &info, &end_info);
    return false;
  }
  const int out_channels = CV_MAT_CN(type);
  if (CV_MAT_DEPTH(type) == CV_8U && bit_depth == 16) {
    png_set_strip_16(png);
  } else {
    png_set_swap(png);  // PNG samples are big-endian; cv::Mat's 16-bit ones native (x86: little)
  }
  if (out_channels < 4) {
    png_set_strip_alpha(png);
  } else {
    png_set_tRNS_to_alpha(png);
  }
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((color_type & PNG_COLOR_MASK_COLOR) == 0 && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if ((color_type & PNG_COLOR_MASK_COLOR) && out_channels > 1) {
    png_set_bgr(png);
  } else if (out_channels > 1) {
    png_set_gray_to_rgb(png);
  } else {
    png_set_rgb_to_gray(png, 1, 0.299, 0.587);  // OpenCV's weights, rounded by libpng
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  state->image->create(static_cast<int>(height), static_cast<int>(width), type);
  state->rows.resize(height);
  for (png_uint_32 y = 0; y < height; ++y) state->rows[y] = state->image->ptr<png_byte>(static_cast<int>(y));
  png_read_image(png, state->rows.data());
  png_read_end(png, end_info);
#ifdef PNG_eXIf_SUPPORTED
  state->has_exif = png_get_valid(png, info, PNG_INFO_eXIf) || png_get_valid(png, end_info, PNG_INFO_eXIf);
#endif
  png_destroy_read_struct(&png, &info, &end_info);
  return true;
}

DecodeStatus DecodePng(const std::string& path, int flags, cv::Mat* image, std::string* error) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) {
    *error = "cannot open the file";
    return DecodeStatus::kFailed;
  }
  if (OutputType(flags, 1, false) < 0) return DecodeStatus::kNotHandled;
  PngState state;
  state.file = file.get();
  state.flags = flags;
  state.image = image;
  if (!DecodePngStream(&state)) {
    *error = state.error;
    image->release();
    return DecodeStatus::kFailed;
  }
  // cv::imread applies an EXIF orientation unless IMREAD_UNCHANGED: leave those to it.
  if (state.has_exif && flags != cv::IMREAD_UNCHANGED) return DecodeStatus::kNotHandled;
  return DecodeStatus::kDecoded;
}

// --- JPEG -----------------------------------------------------------------------------------

struct JpegError {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void JpegErrorExit(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}
void JpegSilent(j_common_ptr) {}  // warnings: the library does not print

// EXIF orientation (tag 0x0112 of IFD0) from an APP1 "Exif\0\0" payload; 0 when absent.
int ExifOrientation(const unsigned char* p, std::size_t size) {
  if (size < 14 || std::memcmp(p, "Exif\0\0", 6) != 0) return 0;
  const unsigned char* t = p + 6;
  const std::size_t n = size - 6;
  const bool little = t[0] == 'I' && t[1] == 'I';
  if (!little && !(t[0] == 'M' && t[1] == 'M')) return 0;
  auto u16 = [&](std::size_t i) -> unsigned { return little ? t[i] | (t[i + 1] << 8) : (t[i] << 8) | t[i + 1]; };
  auto u32 = [&](std::size_t i) -> std::size_t {
    return little ? (std::size_t{t[i]} | (std::size_t{t[i + 1]} << 8) | (std::size_t{t[i + 2]} << 16) | (std::size_t{t[i + 3]} << 24))
                  : ((std::size_t{t[i]} << 24) | (std::size_t{t[i + 1]} << 16) | (std::size_t{t[i + 2]} << 8) | std::size_t{t[i + 3]});
  };
  const std::size_t ifd = u32(4);
  if (ifd + 2 > n) return 0;
  const unsigned entries = u16(ifd);
  for (unsigned k = 0; k < entries; ++k) {
    const std::size_t e = ifd + 2 + 12 * std::size_t{k};
    if (e + 12 > n) return 0;
    if (u16(e) == 0x0112) return static_cast<int>(u16(e + 8));
  }
  return 0;
}

struct JpegState {
  std::FILE* file = nullptr;
  int flags = 0;
  cv::Mat* image = nullptr;
  DecodeStatus status = DecodeStatus::kFailed;
  std::string error;
};

// The output colour space cv::imread (OpenCV 4's JPEG decoder, libjpeg-turbo) asks for.
void DecodeJpegStream(JpegState* state) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.manager);
  err.manager.error_exit = &JpegErrorExit;
  err.manager.output_message = &JpegSilent;
  jpeg_create_decompress(&cinfo);
  if (setjmp(err.jump)) {
    state->error = err.message;
    state->status = DecodeStatus::kFailed;
    jpeg_destroy_decompress(&cinfo);
    return;
  }
  jpeg_stdio_src(&cinfo, state->file);
  jpeg_save_markers(&cinfo, JPEG_APP0 + 1, 0xffff);
  jpeg_read_header(&cinfo, TRUE);
  int orientation = 0;
  for (jpeg_saved_marker_ptr m = cinfo.marker_list; m; m = m->next) {
    if (m->marker == JPEG_APP0 + 1 && orientation == 0) orientation = ExifOrientation(m->data, m->data_length);
  }
  const int type = OutputType(state->flags, cinfo.num_components > 1 ? 3 : 1, false);
  if (type < 0 || cinfo.num_components == 4 || (orientation > 1 && state->flags != cv::IMREAD_UNCHANGED)) {
    state->status = DecodeStatus::kNotHandled;
    jpeg_destroy_decompress(&cinfo);
    return;
  }
  const bool colour = CV_MAT_CN(type) == 3;
  cinfo.out_color_space = colour ? JCS_EXT_BGR : JCS_GRAYSCALE;
  cinfo.out_color_components = colour ? 3 : 1;
  jpeg_start_decompress(&cinfo);
  state->image->create(static_cast<int>(cinfo.output_height), static_cast<int>(cinfo.output_width), type);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = state->image->ptr<JSAMPLE>(static_cast<int>(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  state->status = DecodeStatus::kDecoded;
}

DecodeStatus DecodeJpeg(const std::string& path, int flags, cv::Mat* image, std::string* error) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) {
    *error = "cannot open the file";
    return DecodeStatus::kFailed;
  }
  JpegState state;
  state.file = file.get();
  state.flags = flags;
  state.image = image;
  DecodeJpegStream(&state);
  if (state.status != DecodeStatus::kDecoded) image->release();
  *error = state.error;
  return state.status;
}

// --- PNG encoding ---------------------------------------------------------------------------

struct PngWriteState {
  const cv::Mat* image = nullptr;
  std::vector<png_bytep> rows;
  std::string bytes;
  std::string error;
};

void PngWrite(png_structp png, png_bytep data, png_size_t size) {
  static_cast<PngWriteState*>(png_get_io_ptr(png))->bytes.append(reinterpret_cast<const char*>(data), size);
}
void PngFlush(png_structp) {}

bool EncodePngStream(PngWriteState* state) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state->error, &PngError, &PngWarning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, state, &PngWrite, &PngFlush);
  const int channels = state->image->channels();
  png_set_IHDR(png, info, static_cast<png_uint_32>(state->image->cols), static_cast<png_uint_32>(state->image->rows), 8,
               channels == 1 ? PNG_COLOR_TYPE_GRAY : channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGB_ALPHA,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_set_bgr(png);  // cv::Mat colour images are BGR(A)
  png_write_image(png, state->rows.data());
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

ImageCodec DetectImageCodec(const std::string& b) {
  if (b.size() >= 8 && std::memcmp(b.data(), "\x89PNG\r\n\x1a\n", 8) == 0) return ImageCodec::kPng;
  if (b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xFF && static_cast<unsigned char>(b[1]) == 0xD8 &&
      static_cast<unsigned char>(b[2]) == 0xFF)
    return ImageCodec::kJpeg;
  return ImageCodec::kOther;
}

DecodeStatus DecodePngOrJpeg(const std::string& path, ImageCodec codec, int flags, cv::Mat* image, std::string* error) {
  if (codec == ImageCodec::kPng) return DecodePng(path, flags, image, error);
  if (codec == ImageCodec::kJpeg) return DecodeJpeg(path, flags, image, error);
  return DecodeStatus::kNotHandled;
}

std::string EncodePng(const cv::Mat& image) {
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3 && image.channels() != 4) || image.empty())
    throw InvalidArgumentError("EncodePng: need a non-empty 8-bit image with 1, 3 or 4 channels");
  PngWriteState state;
  state.image = &image;
  state.rows.resize(static_cast<std::size_t>(image.rows));
  for (int y = 0; y < image.rows; ++y) state.rows[static_cast<std::size_t>(y)] = const_cast<png_bytep>(image.ptr<png_byte>(y));
  if (!EncodePngStream(&state)) throw IoError("PNG encoding failed: " + (state.error.empty() ? std::string("libpng error") : state.error));
  return std::move(state.bytes);
}

}  // namespace loopdetect::internal
