// Fast path for the images of EuRoC/ASL folders: 8-bit grayscale, non-interlaced PNG files (what
// the EuRoC recordings and `vins sim` contain). Decoding them is a zlib inflate and one filter
// per row; libpng's Paeth filter for one-byte pixels branches on every pixel, which made PNG
// decoding about a fifth of a `vins run`. Anything else (colour, 16 bit, palette, interlaced,
// unknown chunks) is declined, and the caller decodes the file with OpenCV, so the result stays
// OpenCV's. A damaged PNG (truncated, a CRC that fails, or an 8-bit gray PNG whose image data
// does not decode) is declined with the reason in damage(), so that the caller reports it
// without handing the file to libpng, which prints error lines of its own. A JPEG file cut short
// (no end marker) is declined with its damage() too: libjpeg decodes it without a word, grey
// from the cut down.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace vins::datasets {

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
  /// After decode() returned false for a file with the PNG signature: why it is damaged, or ""
  /// when it is sound (another kind of PNG: let OpenCV decode it). For a JPEG file (always
  /// declined, for OpenCV to decode): that it is cut short, or "".
  const std::string& damage() const { return damage_; }

 private:
  bool decode_file(cv::Mat* image);  // decode() once file_ holds the bytes
  bool decode_png(cv::Mat* image);   // decode() once the file is read and starts like a PNG

  std::string damage_;
  std::string bad_data_;  // decode_png: why an 8-bit gray PNG's image data did not decode
  std::vector<unsigned char> file_;   // the whole file
  std::vector<unsigned char> rows_;   // a group of inflated rows: filter byte + pixels each
  std::vector<unsigned char> zeros_;  // the row above the first
};

}  // namespace vins::datasets
