// Fast path for the images of EuRoC/ASL folders: 8-bit grayscale, non-interlaced PNG files (what
// the EuRoC recordings and `vins sim` contain). Decoding them is a zlib inflate and one filter
// per row; libpng's Paeth filter for one-byte pixels branches on every pixel, which made PNG
// decoding about a fifth of a `vins run`. Anything else (colour, 16 bit, palette, interlaced,
// unknown chunks, JPEG) is declined, and the caller decodes the file with OpenCV, so the result
// stays OpenCV's. A declined PNG or JPEG file is checked first (image_check.h): when OpenCV's
// libpng or libjpeg would print lines of their own on it, or decode it from damaged data, the
// reason is in damage(), for the caller to report instead of handing the file to OpenCV.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace vins::datasets {

/// What a file is by its first bytes: the PNG signature, a JPEG start marker (FF D8), or neither.
enum class ImageFormat { kPng, kJpeg, kOther };

/// Reusable buffers of the decoder (one per reader; not thread-safe).
class GrayPngDecoder {
 public:
  /// Decodes the 8-bit grayscale, non-interlaced PNG file at path into *image (CV_8UC1) and
  /// returns true: pixel for pixel what cv::imread(path, cv::IMREAD_GRAYSCALE) gives. Returns
  /// false, with *image untouched, for any other file: not readable, not such a PNG, a chunk
  /// other than IHDR, IDAT, IEND and text/time/pHYs, a CRC or zlib error, or too much or too
  /// little image data.
  bool decode(const std::string& path, cv::Mat* image);
  /// The same for a PNG file's bytes held in memory (a ROS CompressedImage's data).
  bool decode(const unsigned char* data, std::size_t size, cv::Mat* image);
  /// After decode() returned false: why the file cannot be read, or why the PNG or JPEG file is
  /// damaged or not read (png_damage(), jpeg_damage()); "" when OpenCV decodes it without a
  /// word, and for a file of another format().
  const std::string& damage() const { return damage_; }
  /// After decode(): the format of the file by its first bytes (kOther for an unreadable file).
  ImageFormat format() const { return format_; }

 private:
  bool decode_file(cv::Mat* image);  // decode() once file_ holds the bytes
  bool decode_png(cv::Mat* image);   // decode() once the file is read and starts like a PNG

  std::string damage_;
  ImageFormat format_ = ImageFormat::kOther;
  std::vector<unsigned char> file_;   // the whole file
  std::vector<unsigned char> rows_;   // a group of inflated rows: filter byte + pixels each
  std::vector<unsigned char> zeros_;  // the row above the first
};

}  // namespace vins::datasets
