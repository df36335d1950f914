#include "datasets/image_check.h"

// jpeglib.h needs FILE and size_t declared before it.
#include <cstdio>

#include <jpeglib.h>
#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <csetjmp>
#include <cstdarg>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

namespace vins::datasets {
namespace {

using Parts = std::vector<std::pair<const unsigned char*, std::size_t>>;

std::uint32_t be32(const unsigned char* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}

std::uint32_t be16(const unsigned char* p) {
  return (static_cast<std::uint32_t>(p[0]) << 8) | static_cast<std::uint32_t>(p[1]);
}

/// printf into a std::string.
__attribute__((format(printf, 1, 2))) std::string formatted(const char* format, ...) {
  char text[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(text, sizeof(text), format, args);
  va_end(args);
  return text;
}

std::string beyond_limits_text(const char* what, std::uint64_t width, std::uint64_t height) {
  return formatted(
      "%s of %llux%llu pixels, larger than vins reads (at most %u on a side and %llu "
      "in all)",
      what, static_cast<unsigned long long>(width), static_cast<unsigned long long>(height),
      kMaxImageSide, static_cast<unsigned long long>(kMaxImagePixels));
}

bool beyond_limits(std::uint64_t width, std::uint64_t height) {
  return width > kMaxImageSide || height > kMaxImageSide || width * height > kMaxImagePixels;
}

/// The first message a decoding library gave, and whether it was an error (it stopped) or a
/// warning (it went on). Plain data: it is written from the libraries' callbacks, which leave
/// by longjmp.
struct LibraryMessage {
  char text[256] = {};
  bool error = false;

  void note(const char* message, bool is_error) {
    if (text[0] != '\0') return;
    std::snprintf(text, sizeof(text), "%s",
                  message && message[0] != '\0' ? message : "(no message)");
    error = is_error;
  }
};

// ---------------------------------------------------------------------------------------------
// PNG (ISO/IEC 15948)

struct PngHeader {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  int depth = 0;
  int colour = 0;
  int interlace = 0;
};

constexpr int kPalette = 3;

/// The colour type's name, its samples per pixel and the bit depths it allows; nullptr for a
/// colour type PNG does not have.
struct ColourType {
  const char* name;
  int channels;
  const char* depths;
  unsigned depth_mask;  // bit d set: bit depth d allowed
};

const ColourType* colour_type(int colour) {
  static const ColourType kGray{"gray", 1, "1, 2, 4, 8 or 16", 0x10116};
  static const ColourType kRgb{"RGB", 3, "8 or 16", 0x10100};
  static const ColourType kIndexed{"palette", 1, "1, 2, 4 or 8", 0x116};
  static const ColourType kGrayAlpha{"gray+alpha", 2, "8 or 16", 0x10100};
  static const ColourType kRgba{"RGBA", 4, "8 or 16", 0x10100};
  switch (colour) {
    case 0:
      return &kGray;
    case 2:
      return &kRgb;
    case kPalette:
      return &kIndexed;
    case 4:
      return &kGrayAlpha;
    case 6:
      return &kRgba;
    default:
      return nullptr;
  }
}

/// Bytes of a row of `width` pixels, without its filter byte.
std::uint64_t row_bytes(const PngHeader& h, std::uint64_t width) {
  const auto bits = static_cast<std::uint64_t>(h.depth * colour_type(h.colour)->channels);
  return (width * bits + 7) / 8;
}

/// Reads IHDR's 13 bytes into *h; why they do not describe a PNG that vins reads, or "".
std::string ihdr_damage(const unsigned char* d, PngHeader* h) {
  constexpr std::uint32_t kPngMax = 0x7fffffffU;  // the largest width and height PNG allows
  h->width = be32(d);
  h->height = be32(d + 4);
  h->depth = d[8];
  h->colour = d[9];
  h->interlace = d[12];
  const char* field = "damaged PNG: its header (IHDR) gives";
  if (h->width == 0 || h->width > kPngMax) return formatted("%s a width of %u", field, h->width);
  if (h->height == 0 || h->height > kPngMax) {
    return formatted("%s a height of %u", field, h->height);
  }
  const ColourType* type = colour_type(h->colour);
  if (!type) return formatted("%s colour type %d (PNG has 0, 2, 3, 4 and 6)", field, h->colour);
  if (h->depth > 16 || ((type->depth_mask >> h->depth) & 1U) == 0) {
    return formatted("%s bit depth %d, which colour type %d (%s) does not have (%s)", field,
                     h->depth, h->colour, type->name, type->depths);
  }
  if (d[10] != 0) return formatted("%s compression method %d (PNG has 0)", field, d[10]);
  if (d[11] != 0) return formatted("%s filter method %d (PNG has 0)", field, d[11]);
  if (h->interlace > 1) {
    return formatted("%s interlace method %d (PNG has 0 and 1)", field, h->interlace);
  }
  if (beyond_limits(h->width, h->height)) return beyond_limits_text("PNG", h->width, h->height);
  return "";
}

bool is_type(const unsigned char* type, const char* name) {
  return std::memcmp(type, name, 4) == 0;
}

/// Walks the chunks: lengths, CRCs, types, their order and IHDR's fields. Why the file is
/// damaged, or "" with *h read from IHDR and the IDAT payloads in *idat.
std::string png_structure(const unsigned char* b, std::size_t n, PngHeader* h, Parts* idat) {
  bool palette = false;
  bool idat_done = false;  // a chunk other than IDAT followed the IDATs
  for (std::size_t pos = 8;;) {
    if (n - pos < 12) {
      return formatted("truncated PNG: %zu bytes, the file ends inside a chunk header at byte %zu",
                       n, pos);
    }
    const std::uint32_t length = be32(&b[pos]);
    const unsigned char* type = &b[pos + 4];
    const unsigned char* data = type + 4;
    if (length > n - pos - 12) {
      return formatted("truncated PNG: %zu bytes, chunk at byte %zu claims %u bytes of data", n,
                       pos, length);
    }
    const uLong crc = crc32(crc32(0L, Z_NULL, 0), type, length + 4);
    if (crc != be32(data + length)) {
      return formatted("damaged PNG: the chunk at byte %zu fails its CRC", pos);
    }
    for (int i = 0; i < 4; ++i) {
      const unsigned char c = type[i];
      if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'))) {
        return formatted(
            "damaged PNG: the chunk at byte %zu has the type %02X %02X %02X %02X, "
            "not four letters",
            pos, type[0], type[1], type[2], type[3]);
      }
    }
    const bool first = pos == 8;
    if (first && !is_type(type, "IHDR")) {
      return formatted("damaged PNG: the first chunk is %.4s, not IHDR",
                       reinterpret_cast<const char*>(type));
    }
    if (is_type(type, "IHDR")) {
      if (!first) return formatted("damaged PNG: a second header (IHDR) at byte %zu", pos);
      if (length != 13) {
        return formatted("damaged PNG: its header (IHDR) has %u bytes of data, not 13", length);
      }
      const std::string bad = ihdr_damage(data, h);
      if (!bad.empty()) return bad;
    } else if (is_type(type, "PLTE")) {
      if (!idat->empty()) {
        return formatted("damaged PNG: a palette (PLTE) at byte %zu, after the image data (IDAT)",
                         pos);
      }
      if (palette) return formatted("damaged PNG: a second palette (PLTE) at byte %zu", pos);
      if (h->colour == kPalette && (length == 0 || length % 3 != 0 || length > 3 * 256)) {
        return formatted(
            "damaged PNG: a palette (PLTE) of %u bytes (3 bytes a colour, 1 to 256 colours)",
            length);
      }
      palette = true;
    } else if (is_type(type, "IDAT")) {
      if (h->colour == kPalette && !palette) {
        return "damaged PNG: a palette image without a palette (PLTE) before its image data "
               "(IDAT)";
      }
      if (idat_done) {
        return formatted(
            "damaged PNG: image data (IDAT) at byte %zu, after another chunk that "
            "followed the image data",
            pos);
      }
      idat->emplace_back(data, length);
    } else if (is_type(type, "IEND")) {
      if (idat->empty()) return "damaged PNG: no image data (IDAT) before its end (IEND)";
      return "";
    } else if (type[0] >= 'A' && type[0] <= 'Z') {
      return formatted("PNG with a critical chunk vins does not know: %.4s at byte %zu",
                       reinterpret_cast<const char*>(type), pos);
    }
    if (!idat->empty() && !is_type(type, "IDAT")) idat_done = true;
    pos += 12 + static_cast<std::size_t>(length);
  }
}

/// The passes of the image data: the whole image, or Adam7's seven reduced images.
struct Pass {
  std::uint64_t width;
  std::uint64_t rows;
};

std::vector<Pass> passes(const PngHeader& h) {
  if (h.interlace == 0) return {{h.width, h.height}};
  // Adam7: first column, first row, column step and row step of each pass.
  static constexpr std::array<std::array<std::uint64_t, 4>, 7> kAdam7 = {{{0, 0, 8, 8},
                                                                          {4, 0, 8, 8},
                                                                          {0, 4, 4, 8},
                                                                          {2, 0, 4, 4},
                                                                          {0, 2, 2, 4},
                                                                          {1, 0, 2, 2},
                                                                          {0, 1, 1, 2}}};
  std::vector<Pass> out;
  for (const auto& [x0, y0, dx, dy] : kAdam7) {
    const std::uint64_t w = h.width > x0 ? (h.width - x0 + dx - 1) / dx : 0;
    const std::uint64_t r = h.height > y0 ? (h.height - y0 + dy - 1) / dy : 0;
    out.push_back({w, w == 0 ? 0 : r});  // a pass without columns has no rows
  }
  return out;
}

/// Inflates the IDAT payloads and checks them against the header: exactly the rows of every
/// pass (a filter byte and the row's bytes each), each filter type one of PNG's five, and the
/// zlib stream ending right after them. Why the data is damaged, or "".
std::string png_data_damage(const PngHeader& h, const Parts& idat) {
  const std::vector<Pass> pass = passes(h);
  std::uint64_t total = 0;
  for (const Pass& p : pass) total += p.rows * (1 + row_bytes(h, p.width));
  std::string kind = h.interlace ? "interlaced " : "";
  if (h.depth != 8) kind += std::to_string(h.depth) + "-bit ";
  kind += colour_type(h.colour)->name;
  const std::string lead = formatted(
      "damaged PNG: its image data does not decode to the %ux%u %s pixels of its header: ", h.width,
      h.height, kind.c_str());

  z_stream z{};
  if (inflateInit(&z) != Z_OK) return lead + "zlib cannot start";
  std::array<unsigned char, 1 << 16> buffer{};
  std::size_t next_part = 0;
  std::uint64_t produced = 0;
  std::size_t p = 0;         // pass of the next byte
  std::uint64_t row = 0;     // its row in the pass
  std::uint64_t in_row = 0;  // its offset in the row (0: the filter byte)
  while (p < pass.size() && pass[p].rows == 0) ++p;
  std::string damage;
  bool ended = false;
  while (damage.empty() && !ended) {
    if (z.avail_in == 0) {
      if (next_part == idat.size()) {
        damage = produced < total
                     ? formatted("its zlib stream stops after %llu of the %llu bytes of its rows",
                                 static_cast<unsigned long long>(produced),
                                 static_cast<unsigned long long>(total))
                     : "its zlib stream does not end after the rows";
        break;
      }
      z.next_in = const_cast<Bytef*>(idat[next_part].first);  // zlib's API is not const-correct
      z.avail_in = static_cast<uInt>(idat[next_part].second);
      ++next_part;
      continue;
    }
    z.next_out = buffer.data();
    z.avail_out = static_cast<uInt>(buffer.size());
    const int status = inflate(&z, Z_NO_FLUSH);
    if (status == Z_NEED_DICT) {
      damage = "its zlib stream asks for a preset dictionary";
      break;
    }
    if (status != Z_OK && status != Z_STREAM_END && status != Z_BUF_ERROR) {
      damage = formatted("zlib reports '%s'", z.msg ? z.msg : "an error");
      break;
    }
    const std::size_t got = buffer.size() - z.avail_out;
    if (produced + got > total) {
      damage = formatted("it inflates to more than the %llu bytes of its rows",
                         static_cast<unsigned long long>(total));
      break;
    }
    for (std::size_t i = 0; i < got && damage.empty();) {
      const std::uint64_t row_length = 1 + row_bytes(h, pass[p].width);
      if (in_row == 0 && buffer[i] > 4) {
        damage = h.interlace ? formatted(
                                   "row %llu of interlace pass %zu has the filter type %d (PNG "
                                   "has 0 to 4)",
                                   static_cast<unsigned long long>(row), p + 1, buffer[i])
                             : formatted("row %llu has the filter type %d (PNG has 0 to 4)",
                                         static_cast<unsigned long long>(row), buffer[i]);
        break;
      }
      const std::uint64_t step = std::min<std::uint64_t>(row_length - in_row, got - i);
      i += static_cast<std::size_t>(step);
      in_row += step;
      if (in_row == row_length) {
        in_row = 0;
        if (++row == pass[p].rows) {
          row = 0;
          do {
            ++p;
          } while (p < pass.size() && pass[p].rows == 0);
        }
      }
    }
    produced += got;
    if (status == Z_STREAM_END) {
      ended = true;
      if (damage.empty() && produced < total) {
        damage = formatted("it inflates to %llu bytes, not the %llu of its rows",
                           static_cast<unsigned long long>(produced),
                           static_cast<unsigned long long>(total));
      }
    }
  }
  if (damage.empty()) {
    std::size_t after = z.avail_in;
    for (std::size_t i = next_part; i < idat.size(); ++i) after += idat[i].second;
    if (after > 0) damage = formatted("%zu bytes follow the end of its zlib stream", after);
  }
  inflateEnd(&z);
  return damage.empty() ? "" : lead + damage;
}

// libpng run over the file from memory, as OpenCV's decoder runs it: the header, every row of
// every pass, then the chunks after the image data. Its messages go to a LibraryMessage.

struct LibpngRun {
  const unsigned char* data;
  std::size_t size;
  std::size_t pos;
  LibraryMessage message;
};

void libpng_read(png_structp png, png_bytep out, png_size_t n) {
  auto* run = static_cast<LibpngRun*>(png_get_io_ptr(png));
  if (n > run->size - run->pos) png_error(png, "Read Error");  // what libpng's file reader says
  std::memcpy(out, run->data + run->pos, n);
  run->pos += n;
}

void libpng_error(png_structp png, png_const_charp text) {
  static_cast<LibpngRun*>(png_get_error_ptr(png))->message.note(text, true);
  png_longjmp(png, 1);
}

void libpng_warning(png_structp png, png_const_charp text) {
  static_cast<LibpngRun*>(png_get_error_ptr(png))->message.note(text, false);
}

/// row: room for one row of the full width. No C++ object lives in this frame: libpng's errors
/// leave it by longjmp.
void run_libpng(LibpngRun* run, unsigned char* row) {
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, run, libpng_error, libpng_warning);
  if (!png) {
    run->message.note("cannot start libpng", true);
    return;
  }
  png_infop info = png_create_info_struct(png);
  png_infop end = info ? png_create_info_struct(png) : nullptr;
  if (!end) {
    run->message.note("cannot start libpng", true);
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    return;
  }
  if (setjmp(png_jmpbuf(png)) == 0) {
    png_set_read_fn(png, run, libpng_read);
    png_read_info(png, info);
    const int pass_count = png_set_interlace_handling(png);
    png_read_update_info(png, info);
    const png_uint_32 height = png_get_image_height(png, info);
    for (int p = 0; p < pass_count; ++p) {
      for (png_uint_32 y = 0; y < height; ++y) png_read_row(png, row, nullptr);
    }
    png_read_end(png, end);
  }
  png_destroy_read_struct(&png, &info, &end);
}

// ---------------------------------------------------------------------------------------------
// JPEG (ITU-T T.81)

/// Walks the marker segments and the entropy-coded data between them, up to the end marker
/// (EOI): each segment whole, a frame header (SOF) of a size vins reads before the first scan
/// (SOS), and data after each scan header. Bytes after EOI (padding) are ignored, as libjpeg
/// ignores them; an EOI inside a segment (an EXIF thumbnail's) is skipped with the segment.
std::string jpeg_structure(const unsigned char* b, std::size_t n) {
  const std::string cut = "truncated JPEG: " + std::to_string(n) + " bytes, ";
  bool frame = false;
  bool scan = false;
  std::size_t pos = 2;
  while (true) {
    if (pos >= n) {
      return cut + (scan ? "without the end marker (FF D9)" : "ending before its image data");
    }
    if (b[pos] != 0xFF) {
      return formatted("damaged JPEG: byte %zu is %02X where a marker (FF) must start", pos,
                       b[pos]);
    }
    while (pos + 1 < n && b[pos + 1] == 0xFF) ++pos;  // fill bytes
    if (pos + 1 >= n) {
      return cut + (scan ? "without the end marker (FF D9)" : "ending before its image data");
    }
    const unsigned char marker = b[pos + 1];
    if (marker == 0xD9) {
      if (!scan) return "damaged JPEG: it ends (FF D9) before any image data (SOS)";
      return "";
    }
    if (marker == 0xD8)
      return formatted("damaged JPEG: a second start marker (FF D8) at byte %zu", pos);
    if (marker == 0x00)
      return formatted("damaged JPEG: FF 00 at byte %zu, which is no marker", pos);
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {  // no length field
      pos += 2;
      continue;
    }
    if (pos + 4 > n) return cut + "ending inside a marker segment";
    const std::size_t length = be16(&b[pos + 2]);
    if (length < 2) {
      return formatted("damaged JPEG: the marker segment at byte %zu claims a length of %zu", pos,
                       length);
    }
    if (pos + 2 + length > n) return cut + "ending inside a marker segment";
    const unsigned char* d = &b[pos + 4];
    const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 &&
                     marker != 0xCC;  // DHT, JPG and DAC share the range
    if (sof) {
      if (frame) return formatted("damaged JPEG: a second frame header (SOF) at byte %zu", pos);
      if (length < 8 || length != 8 + 3 * static_cast<std::size_t>(d[5]) || d[5] == 0) {
        return formatted(
            "damaged JPEG: the frame header (SOF) at byte %zu has %zu bytes for %d "
            "components",
            pos, length, d[5]);
      }
      const std::uint32_t height = be16(d + 1);
      const std::uint32_t width = be16(d + 3);
      if (width == 0 || height == 0) {
        return formatted("damaged JPEG: its frame header (SOF) gives a size of %ux%u", width,
                         height);
      }
      if (beyond_limits(width, height)) return beyond_limits_text("JPEG", width, height);
      frame = true;
    }
    pos += 2 + length;
    if (marker != 0xDA) continue;
    if (!frame) {
      return formatted("damaged JPEG: image data (SOS) at byte %zu before the frame header (SOF)",
                       pos - 2 - length);
    }
    const std::size_t start = pos;
    while (pos < n) {  // entropy-coded data: FF is followed by 00 (a data byte) or a restart
      if (b[pos] != 0xFF) {
        ++pos;
        continue;
      }
      if (pos + 1 >= n) break;
      const unsigned char next = b[pos + 1];
      if (next == 0x00 || (next >= 0xD0 && next <= 0xD7)) {
        pos += 2;
      } else if (next == 0xFF) {
        ++pos;
      } else {
        break;
      }
    }
    if (pos + 1 >= n) return cut + "without the end marker (FF D9)";
    if (pos == start) {
      return formatted("damaged JPEG: the scan at byte %zu has no data", start - 2 - length);
    }
    scan = true;
  }
}

// libjpeg run over the file from memory, as OpenCV's decoder runs it for a gray image: the
// header, every scanline, the end. Its first warning or error goes to a LibraryMessage (its
// default handler prints the first warning and goes on).

struct LibjpegRun {
  jpeg_error_mgr manager;  // first: libjpeg's pointer to it is a pointer to the run
  std::jmp_buf jump;
  LibraryMessage message;
};

void libjpeg_note(j_common_ptr cinfo, bool error) {
  char text[JMSG_LENGTH_MAX];
  (*cinfo->err->format_message)(cinfo, text);
  reinterpret_cast<LibjpegRun*>(cinfo->err)->message.note(text, error);
}

void libjpeg_error(j_common_ptr cinfo) {
  libjpeg_note(cinfo, true);
  std::longjmp(reinterpret_cast<LibjpegRun*>(cinfo->err)->jump, 1);
}

void libjpeg_emit(j_common_ptr cinfo, int level) {
  if (level >= 0) return;  // trace messages, which libjpeg prints only when asked to
  libjpeg_note(cinfo, false);
  ++cinfo->err->num_warnings;
}

/// No C++ object lives in this frame: libjpeg's errors leave it by longjmp.
void run_libjpeg(LibjpegRun* run, const unsigned char* data, std::size_t size) {
  jpeg_decompress_struct cinfo{};
  cinfo.err = jpeg_std_error(&run->manager);
  run->manager.error_exit = libjpeg_error;
  run->manager.emit_message = libjpeg_emit;
  if (setjmp(run->jump) == 0) {
    jpeg_create_decompress(&cinfo);
    jpeg_mem_src(&cinfo, data, static_cast<unsigned long>(size));
    jpeg_read_header(&cinfo, TRUE);
    // OpenCV's choice for a gray image: gray, or CMYK for a four-component image.
    cinfo.out_color_space = cinfo.num_components == 4 ? JCS_CMYK : JCS_GRAYSCALE;
    jpeg_start_decompress(&cinfo);
    JSAMPARRAY row = (*cinfo.mem->alloc_sarray)(reinterpret_cast<j_common_ptr>(&cinfo), JPOOL_IMAGE,
                                                cinfo.output_width * cinfo.output_components, 1);
    while (cinfo.output_scanline < cinfo.output_height) jpeg_read_scanlines(&cinfo, row, 1);
    jpeg_finish_decompress(&cinfo);
  }
  jpeg_destroy_decompress(&cinfo);
}

}  // namespace

std::string png_damage(const unsigned char* data, std::size_t size) {
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (size < 8 || std::memcmp(data, kSignature, 8) != 0) return "not a PNG file (no signature)";
  PngHeader header;
  Parts idat;
  std::string damage = png_structure(data, size, &header, &idat);
  if (!damage.empty()) return damage;
  LibpngRun run{data, size, 0, {}};
  std::vector<unsigned char> row(row_bytes(header, header.width));
  run_libpng(&run, row.data());
  if (run.message.text[0] == '\0') return "";
  // libpng's complaint, said plainly when it concerns the image data.
  damage = png_data_damage(header, idat);
  if (!damage.empty()) return damage;
  return formatted(run.message.error ? "PNG that libpng cannot read (libpng: %s)"
                                     : "PNG that libpng reads only with a warning (libpng: %s)",
                   run.message.text);
}

std::string jpeg_damage(const unsigned char* data, std::size_t size) {
  if (size < 2 || data[0] != 0xFF || data[1] != 0xD8) return "not a JPEG file (no start marker)";
  std::string damage = jpeg_structure(data, size);
  if (!damage.empty()) return damage;
  LibjpegRun run{};
  run_libjpeg(&run, data, size);
  if (run.message.text[0] == '\0') return "";
  return formatted(run.message.error ? "JPEG that libjpeg cannot read (libjpeg: %s)"
                                     : "JPEG that libjpeg reads only with a warning (libjpeg: %s)",
                   run.message.text);
}

}  // namespace vins::datasets
