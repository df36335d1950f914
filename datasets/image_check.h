// Checks of the PNG and JPEG files that the fast decoder (png_gray.h) does not decode, made
// before OpenCV decodes them. OpenCV's libpng and libjpeg print lines of their own to stderr on
// a damaged file, and decode some damaged files with no more than such a line. Each check says
// in one line why a file is not read, or gives "" for a file that OpenCV decodes without a
// word. The usual damage is named here in plain terms (the chunks or marker segments, the
// header's fields, the amount of image data); the rest is found by running libpng or libjpeg
// over the file first, with their messages caught instead of printed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace vins::datasets {

/// Images wider or taller than kMaxImageSide, or of more than kMaxImagePixels pixels, are not
/// read: no camera of a visual-inertial rig comes near, and a damaged header that claims such a
/// size would cost seconds and gigabytes before its data is found wanting.
constexpr std::uint32_t kMaxImageSide = 1U << 16;
constexpr std::uint64_t kMaxImagePixels = 1ULL << 26;

/// For a file that starts with the PNG signature: why it is damaged or not read, or "".
std::string png_damage(const unsigned char* data, std::size_t size);

/// For a file that starts with a JPEG start marker (FF D8): why it is damaged or not read, or "".
std::string jpeg_damage(const unsigned char* data, std::size_t size);

}  // namespace vins::datasets
