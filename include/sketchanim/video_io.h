// Video input (streamed) and output. Frames are OpenCV matrices: input frames
// are CV_8UC3 BGR, output frames CV_8UC4 BGRA (alpha used by GIF, WebM and PNG
// sequences; MP4 composites over the writer's background colour).
#pragma once
#include <memory>
#include <opencv2/core.hpp>
#include <string>

namespace sketchanim {

struct VideoInfo {
  int width = 0;
  int height = 0;
  double fps = 0;       ///< frames per second (GIF: from the mean frame delay)
  int frameCount = 0;   ///< number of frames (counted exactly for GIF and frame folders)
  std::string format;   ///< "mp4", "mov", "webm", "avi", "gif", "frames"
};

struct VideoLimits {
  int maxSide = 4096;        ///< refuse videos wider or taller than this
  int maxFrames = 10000;     ///< refuse videos with more frames than this
};

/// Streams frames from MP4, MOV, WebM, AVI, animated GIF, or a directory of
/// numbered PNG/JPEG frames (sorted by the number in the name). Only one
/// frame is held at a time. The constructor opens the source and reads its
/// info; throws InputError("<path>: <problem>") for a missing, empty,
/// truncated or corrupt video, or one with zero frames.
class VideoReader {
 public:
  explicit VideoReader(const std::string& path, const VideoLimits& limits = {});
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  const VideoInfo& info() const;
  const std::string& path() const;
  /// Reads the next frame into bgr (CV_8UC3). Returns false at the end.
  /// Throws InputError if a frame cannot be decoded mid-stream.
  bool read(cv::Mat& bgr);
  /// Index of the frame the next read() returns.
  int position() const;
  /// Starts again from frame 0.
  void rewind();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Reads frame 0 only.
cv::Mat readFirstFrame(const std::string& path);

/// Output format from the path: ".mp4", ".gif", ".webm", or (no extension /
/// existing directory) a PNG sequence folder.
enum class VideoFormat { Mp4, Gif, WebM, PngSequence };
/// Throws InputError for an unsupported extension.
VideoFormat videoFormatFromPath(const std::string& path);

struct VideoWriteOptions {
  double fps = 24;
  /// Background used where frames are transparent for formats without alpha
  /// (MP4), and for GIF/WebM/PNG when transparent == false. BGR.
  cv::Scalar background = cv::Scalar(255, 255, 255);
  /// Keep transparency (GIF: one transparent palette index; WebM: VP9 alpha;
  /// PNG: alpha channel). Ignored for MP4.
  bool transparent = true;
  int crf = 20;  ///< quality for MP4 (H.264) and WebM (VP9)
};

/// Writes frames (CV_8UC4 BGRA, all the same size) to a video file or PNG
/// folder, under a temporary name in the target folder; close() finishes the
/// file and renames it onto the final path. Destroying an unclosed writer
/// removes the temporary output. MP4 frames are padded to even dimensions.
/// Throws InputError (naming the output path) on any failure.
class VideoWriter {
 public:
  VideoWriter(const std::string& path, int width, int height, const VideoWriteOptions& options = {});
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  void write(const cv::Mat& bgra);
  void close();
  int framesWritten() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace sketchanim
