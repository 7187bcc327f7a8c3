// A video file written frame by frame; the file name's extension picks the format:
//   .mp4   H.264 (avc1) through OpenCV's FFmpeg backend, else MPEG-4 Part 2 (mp4v)
//   .avi   Motion JPEG
//   .gif   an animated GIF for slides (gif_encoder.h)
//   .webp  an animated WebP (libwebpmux), lossy at quality 90
// A format or codec this machine cannot write is refused at open with an error naming the
// formats it can.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace segnav::backend::media {

struct VideoFormat {
  std::string extension;  // "mp4"
  std::string codec;      // FourCC for OpenCV's writers ("avc1"), or "gif" / "webp"
  std::string name;       // "H.264"
};

// The formats this machine writes, probed once (a tiny file is opened with each candidate).
const std::vector<VideoFormat>& available_video_formats();
// "mp4 (H.264, avc1), mp4 (MPEG-4 Part 2, mp4v), avi (Motion JPEG, MJPG), gif, webp"
std::string describe_video_formats(const std::vector<VideoFormat>& formats);

class VideoFile {
 public:
  // `codec`: a FourCC to use instead of the extension's first available one (e.g. "mp4v").
  // Throws segnav::Error naming the path, or the formats available when this one is not.
  VideoFile(const std::string& path, cv::Size size, double fps, const std::string& codec = "");
  ~VideoFile();
  VideoFile(const VideoFile&) = delete;
  VideoFile& operator=(const VideoFile&) = delete;

  void add(const cv::Mat& bgr);  // a BGR frame of the file's size
  void close();                  // finishes the file (also done by the destructor)
  const VideoFormat& format() const { return format_; }
  int frames() const { return frames_; }

 private:
  struct Writer;
  std::unique_ptr<Writer> writer_;
  VideoFormat format_;
  std::string path_;
  cv::Size size_;
  int frames_ = 0;
};

}  // namespace segnav::backend::media
