// An animated GIF (GIF89a) written frame by frame, for slides: every frame on one fixed palette of
// 6 x 7 x 6 colour levels with ordered (4 x 4 Bayer) dithering, so a still part of the picture
// stays still from frame to frame, and LZW-compressed as the format specifies. Loops forever.
#pragma once

#include <cstdint>
#include <fstream>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace segnav::backend::media {

class GifEncoder {
 public:
  // Throws segnav::Error when `path` cannot be written.
  GifEncoder(const std::string& path, cv::Size size, double fps);
  // A BGR frame of the encoder's size.
  void add(const cv::Mat& bgr);
  void close();  // writes the trailer; also done by the destructor
  ~GifEncoder();
  GifEncoder(const GifEncoder&) = delete;
  GifEncoder& operator=(const GifEncoder&) = delete;

  // The palette index of each pixel, as add() writes it (exposed for the test).
  static std::vector<std::uint8_t> quantise(const cv::Mat& bgr);
  static cv::Vec3b palette_colour(std::uint8_t index);  // BGR

 private:
  std::ofstream out_;
  std::string path_;
  cv::Size size_;
  int delay_cs_;  // per frame, hundredths of a second
  bool closed_ = false;
};

}  // namespace segnav::backend::media
