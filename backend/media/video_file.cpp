#include "backend/media/video_file.h"

#include <webp/encode.h>
#include <webp/mux.h>

#include <filesystem>
#include <fstream>
#include <opencv2/videoio.hpp>

#include "backend/media/gif_encoder.h"
#include "sims/core/check.h"

namespace segnav::backend::media {
namespace {

const std::vector<VideoFormat> kCandidates = {{"mp4", "avc1", "H.264"},
                                              {"mp4", "mp4v", "MPEG-4 Part 2"},
                                              {"avi", "MJPG", "Motion JPEG"},
                                              {"gif", "gif", "animated GIF"},
                                              {"webp", "webp", "animated WebP"}};

int fourcc_of(const std::string& codec) {
  SEGNAV_CHECK(codec.size() == 4, "a codec is a FourCC of four characters (avc1, mp4v, MJPG), not '" + codec + "'");
  return cv::VideoWriter::fourcc(codec[0], codec[1], codec[2], codec[3]);
}

bool opencv_writes(const std::string& extension, const std::string& codec) {
  const auto probe = std::filesystem::temp_directory_path() /
                     ("segnav-codec-probe-" + std::to_string(::getpid()) + "-" + codec + "." + extension);
  bool ok = false;
  {
    cv::VideoWriter w(probe.string(), cv::CAP_FFMPEG, fourcc_of(codec), 10, cv::Size(16, 16));
    if (!w.isOpened()) w.open(probe.string(), cv::CAP_OPENCV_MJPEG, fourcc_of(codec), 10, cv::Size(16, 16));
    ok = w.isOpened();
  }
  std::error_code ignored;
  std::filesystem::remove(probe, ignored);
  return ok;
}

std::string extension_of(const std::string& path) {
  auto e = std::filesystem::path(path).extension().string();
  if (!e.empty()) e.erase(0, 1);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace

const std::vector<VideoFormat>& available_video_formats() {
  static const std::vector<VideoFormat> formats = [] {
    std::vector<VideoFormat> found;
    for (const auto& f : kCandidates)
      if (f.codec == "gif" || f.codec == "webp" || opencv_writes(f.extension, f.codec)) found.push_back(f);
    return found;
  }();
  return formats;
}

std::string describe_video_formats(const std::vector<VideoFormat>& formats) {
  std::string text;
  for (const auto& f : formats)
    text += (text.empty() ? "" : ", ") + f.extension +
            (f.codec == f.extension ? "" : " (" + f.name + ", " + f.codec + ")");
  return text.empty() ? "none" : text;
}

struct VideoFile::Writer {
  cv::VideoWriter opencv;
  std::unique_ptr<GifEncoder> gif;
  WebPAnimEncoder* webp = nullptr;
  WebPConfig webp_config;
  double fps = 10;
  ~Writer() {
    if (webp) WebPAnimEncoderDelete(webp);
  }
};

VideoFile::VideoFile(const std::string& path, cv::Size size, double fps, const std::string& codec)
    : writer_(std::make_unique<Writer>()), path_(path), size_(size) {
  SEGNAV_CHECK(fps > 0 && fps <= 240, "frames per second must be in (0, 240], not " + std::to_string(fps));
  SEGNAV_CHECK(size.width >= 16 && size.height >= 16 && size.width % 2 == 0 && size.height % 2 == 0,
               "a video's frames must be even-sized and at least 16x16, not " + std::to_string(size.width) + "x" +
                   std::to_string(size.height));
  const auto& available = available_video_formats();
  const std::string extension = extension_of(path);
  const VideoFormat* chosen = nullptr;
  for (const auto& f : available)
    if (f.extension == extension && (codec.empty() || f.codec == codec)) {
      chosen = &f;
      break;
    }
  if (!chosen)
    throw Error("cannot write " + path + ": " +
                (codec.empty() ? "no writer for '." + extension + "' files" : "codec '" + codec + "' in '." + extension + "' files") +
                " on this machine; it writes " + describe_video_formats(available));
  format_ = *chosen;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  writer_->fps = fps;
  if (format_.codec == "gif") {
    writer_->gif = std::make_unique<GifEncoder>(path, size, fps);
  } else if (format_.codec == "webp") {
    WebPAnimEncoderOptions options;
    SEGNAV_CHECK(WebPAnimEncoderOptionsInit(&options), "libwebpmux does not match its header");
    options.anim_params.loop_count = 0;
    writer_->webp = WebPAnimEncoderNew(size.width, size.height, &options);
    SEGNAV_CHECK(writer_->webp, "cannot start an animated WebP of " + std::to_string(size.width) + "x" + std::to_string(size.height));
    SEGNAV_CHECK(WebPConfigInit(&writer_->webp_config), "libwebp does not match its header");
    writer_->webp_config.quality = 90;
    SEGNAV_CHECK(std::ofstream(path, std::ios::binary).good(), "cannot write " + path);
  } else {
    const int fourcc = fourcc_of(format_.codec);
    if (!writer_->opencv.open(path, cv::CAP_FFMPEG, fourcc, fps, size))
      writer_->opencv.open(path, cv::CAP_OPENCV_MJPEG, fourcc, fps, size);
    SEGNAV_CHECK(writer_->opencv.isOpened(), "cannot write " + path + " as " + format_.name);
  }
}

VideoFile::~VideoFile() {
  try {
    close();
  } catch (const std::exception&) {
  }
}

void VideoFile::add(const cv::Mat& bgr) {
  SEGNAV_CHECK(writer_, "the video " + path_ + " is already closed");
  SEGNAV_CHECK(bgr.type() == CV_8UC3 && bgr.size() == size_,
               "a video frame must be 8-bit BGR of " + std::to_string(size_.width) + "x" + std::to_string(size_.height));
  if (writer_->gif) {
    writer_->gif->add(bgr);
  } else if (writer_->webp) {
    WebPPicture picture;
    SEGNAV_CHECK(WebPPictureInit(&picture), "libwebp does not match its header");
    picture.use_argb = 1;
    picture.width = bgr.cols;
    picture.height = bgr.rows;
    const cv::Mat packed = bgr.isContinuous() ? bgr : bgr.clone();
    SEGNAV_CHECK(WebPPictureImportBGR(&picture, packed.data, static_cast<int>(packed.step)), "out of memory for a WebP frame");
    const int timestamp_ms = static_cast<int>(std::lround(frames_ * 1000.0 / writer_->fps));
    const bool added = WebPAnimEncoderAdd(writer_->webp, &picture, timestamp_ms, &writer_->webp_config);
    WebPPictureFree(&picture);
    SEGNAV_CHECK(added, std::string("WebP frame: ") + WebPAnimEncoderGetError(writer_->webp));
  } else {
    writer_->opencv.write(bgr);
  }
  ++frames_;
}

void VideoFile::close() {
  if (!writer_) return;
  auto writer = std::move(writer_);
  if (writer->gif) {
    writer->gif->close();
  } else if (writer->webp) {
    const int end_ms = static_cast<int>(std::lround(frames_ * 1000.0 / writer->fps));
    SEGNAV_CHECK(WebPAnimEncoderAdd(writer->webp, nullptr, end_ms, nullptr), "finishing the WebP failed");
    WebPData data;
    WebPDataInit(&data);
    SEGNAV_CHECK(WebPAnimEncoderAssemble(writer->webp, &data), "assembling the WebP failed");
    std::ofstream out(path_, std::ios::binary);
    out.write(reinterpret_cast<const char*>(data.bytes), static_cast<std::streamsize>(data.size));
    WebPDataClear(&data);
    SEGNAV_CHECK(out.good(), "writing " + path_ + " failed");
  } else {
    writer->opencv.release();
  }
}

}  // namespace segnav::backend::media
