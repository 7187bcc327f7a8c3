#include "backend/media/gif_encoder.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "sims/core/check.h"

namespace segnav::backend::media {
namespace {

constexpr int kRed = 6, kGreen = 7, kBlue = 6;  // 252 of the 256 palette entries
constexpr int kBayer[4][4] = {{0, 8, 2, 10}, {12, 4, 14, 6}, {3, 11, 1, 9}, {15, 7, 13, 5}};

int level_of(int value, int levels, int x, int y) {
  const double step = 255.0 / (levels - 1);
  const double dithered = value + (kBayer[y & 3][x & 3] / 16.0 - 0.5 + 1.0 / 32) * step;
  return std::clamp(static_cast<int>(std::lround(dithered / step)), 0, levels - 1);
}

void put16(std::ofstream& out, int v) {
  out.put(static_cast<char>(v & 0xff));
  out.put(static_cast<char>((v >> 8) & 0xff));
}

// LZW codes, least significant bit first, in sub-blocks of at most 255 bytes.
class CodeWriter {
 public:
  explicit CodeWriter(std::ofstream& out) : out_(out) {}
  void write(int code, int bits) {
    buffer_ |= static_cast<std::uint32_t>(code) << count_;
    count_ += bits;
    while (count_ >= 8) {
      byte(static_cast<std::uint8_t>(buffer_ & 0xff));
      buffer_ >>= 8;
      count_ -= 8;
    }
  }
  void finish() {
    if (count_ > 0) byte(static_cast<std::uint8_t>(buffer_ & 0xff));
    flush();
    out_.put(0);  // block terminator
  }

 private:
  void byte(std::uint8_t b) {
    block_.push_back(b);
    if (block_.size() == 255) flush();
  }
  void flush() {
    if (block_.empty()) return;
    out_.put(static_cast<char>(block_.size()));
    out_.write(reinterpret_cast<const char*>(block_.data()), static_cast<std::streamsize>(block_.size()));
    block_.clear();
  }
  std::ofstream& out_;
  std::uint32_t buffer_ = 0;
  int count_ = 0;
  std::vector<std::uint8_t> block_;
};

// GIF's variable-length LZW with 8-bit pixels: clear code 256, end code 257, codes up to 12 bits,
// the table cleared when it is full.
void write_lzw(std::ofstream& out, const std::vector<std::uint8_t>& pixels) {
  constexpr int kClear = 256, kEnd = 257, kMaxCode = 4095;
  out.put(8);  // minimum code size
  CodeWriter codes(out);
  std::unordered_map<std::uint32_t, int> table;
  table.reserve(8192);
  int size = 9, last = kEnd;
  codes.write(kClear, size);
  int current = -1;
  for (const auto p : pixels) {
    if (current < 0) {
      current = p;
      continue;
    }
    const std::uint32_t key = static_cast<std::uint32_t>(current) << 8 | p;
    if (const auto it = table.find(key); it != table.end()) {
      current = it->second;
      continue;
    }
    codes.write(current, size);
    table.emplace(key, ++last);
    if (last >= (1 << size)) ++size;
    if (last == kMaxCode) {
      codes.write(kClear, size);
      table.clear();
      size = 9;
      last = kEnd;
    }
    current = p;
  }
  if (current >= 0) codes.write(current, size);
  codes.write(kEnd, size);
  codes.finish();
}

}  // namespace

std::vector<std::uint8_t> GifEncoder::quantise(const cv::Mat& bgr) {
  SEGNAV_CHECK(bgr.type() == CV_8UC3, "a GIF frame must be 8-bit BGR");
  std::vector<std::uint8_t> indices(static_cast<std::size_t>(bgr.rows) * static_cast<std::size_t>(bgr.cols));
  for (int y = 0; y < bgr.rows; ++y) {
    const auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const int r = level_of(row[x][2], kRed, x, y), g = level_of(row[x][1], kGreen, x, y),
                b = level_of(row[x][0], kBlue, x, y);
      indices[static_cast<std::size_t>(y) * static_cast<std::size_t>(bgr.cols) + static_cast<std::size_t>(x)] =
          static_cast<std::uint8_t>((r * kGreen + g) * kBlue + b);
    }
  }
  return indices;
}

cv::Vec3b GifEncoder::palette_colour(std::uint8_t index) {
  if (index >= kRed * kGreen * kBlue) return {0, 0, 0};
  const int b = index % kBlue, g = index / kBlue % kGreen, r = index / (kBlue * kGreen);
  auto value = [](int level, int levels) { return static_cast<unsigned char>(std::lround(level * 255.0 / (levels - 1))); };
  return {value(b, kBlue), value(g, kGreen), value(r, kRed)};
}

GifEncoder::GifEncoder(const std::string& path, cv::Size size, double fps)
    : out_(path, std::ios::binary), path_(path), size_(size),
      delay_cs_(std::max(2, static_cast<int>(std::lround(100.0 / std::max(fps, 1e-3))))) {
  SEGNAV_CHECK(out_.good(), "cannot write " + path);
  SEGNAV_CHECK(size.width > 0 && size.height > 0 && size.width < 65536 && size.height < 65536,
               "a GIF's frames must be 1..65535 pixels on each side");
  out_.write("GIF89a", 6);
  put16(out_, size.width);
  put16(out_, size.height);
  out_.put(static_cast<char>(0xf7));  // a global colour table of 256 entries, 8 bits per primary
  out_.put(0);                        // background colour index
  out_.put(0);                        // pixel aspect ratio: square
  for (int i = 0; i < 256; ++i) {
    const auto c = palette_colour(static_cast<std::uint8_t>(i));
    out_.put(static_cast<char>(c[2]));
    out_.put(static_cast<char>(c[1]));
    out_.put(static_cast<char>(c[0]));
  }
  // The NETSCAPE2.0 application extension: loop forever.
  out_.put(0x21);
  out_.put(static_cast<char>(0xff));
  out_.put(11);
  out_.write("NETSCAPE2.0", 11);
  out_.put(3);
  out_.put(1);
  put16(out_, 0);
  out_.put(0);
}

void GifEncoder::add(const cv::Mat& bgr) {
  SEGNAV_CHECK(!closed_, "the GIF " + path_ + " is already closed");
  SEGNAV_CHECK(bgr.size() == size_, "a GIF frame of " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                        " in a GIF of " + std::to_string(size_.width) + "x" + std::to_string(size_.height));
  // Graphic control extension: the frame's delay; no transparency.
  out_.put(0x21);
  out_.put(static_cast<char>(0xf9));
  out_.put(4);
  out_.put(0);
  put16(out_, delay_cs_);
  out_.put(0);
  out_.put(0);
  // Image descriptor: the whole screen, the global colour table, not interlaced.
  out_.put(0x2c);
  put16(out_, 0);
  put16(out_, 0);
  put16(out_, size_.width);
  put16(out_, size_.height);
  out_.put(0);
  write_lzw(out_, quantise(bgr));
  SEGNAV_CHECK(out_.good(), "writing " + path_ + " failed");
}

void GifEncoder::close() {
  if (closed_) return;
  closed_ = true;
  out_.put(0x3b);
  out_.close();
  SEGNAV_CHECK(!out_.fail(), "writing " + path_ + " failed");
}

GifEncoder::~GifEncoder() {
  try {
    close();
  } catch (const std::exception&) {
  }
}

}  // namespace segnav::backend::media
