// Video input (streamed) and output. Frames are OpenCV matrices: input frames
// are CV_8UC3 BGR, output frames CV_8UC4 BGRA (alpha used by GIF, WebM and PNG
// sequences; MP4 composites over the writer's background colour).
//
// Readers: MP4/MOV/WebM/AVI (and anything else FFmpeg opens) through
// cv::VideoCapture; animated GIF through our own decoder (gif.h) for exact
// frame counts and per-frame delays; a folder of numbered PNG/JPEG/WebP/BMP
// frames. Transparent pixels (GIF, PNG frames) are composited over white.
//
// Writers: MP4 (H.264, yuv420p) and WebM (VP9, yuva420p when transparent)
// pipe raw frames into the `ffmpeg` program found on PATH (spawned with an
// argument vector, never a shell); GIF by our own encoder; PNG sequence
// folders with frame_00000.png, frame_00001.png, ...
#pragma once
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace sketchanim {

struct VideoInfo {
  int width = 0;
  int height = 0;
  double fps = 0;       ///< frames per second (GIF: frames / total effective delay)
  int frameCount = 0;   ///< number of frames, counted exactly (see VideoReader)
  std::string format;   ///< "mp4", "mov", "webm", "avi", "gif", "frames" (else the lower-case extension)
  std::string warning;  ///< non-empty when something looked off (e.g. header frame count != decoded count)
};

struct VideoLimits {
  int maxSide = 4096;        ///< refuse videos wider or taller than this
  int maxFrames = 10000;     ///< refuse videos with more frames than this
};

/// The limits VideoReader uses when none are passed: VideoLimits{} unless the
/// program changed them (the CLI's --max-video-side / --max-video-frames).
VideoLimits& videoLimitDefaults();

/// Frame rate reported for a folder of frames (it carries none).
constexpr double kFrameFolderFps = 24.0;

/// Streams frames from MP4, MOV, WebM, AVI, animated GIF, or a directory of
/// numbered PNG/JPEG frames (sorted by the last number in the name; files
/// that are not images are ignored). Only one frame is held at a time. The
/// constructor opens the source and reads its info; throws
/// InputError("<path>: <problem>") for a missing, empty, truncated or corrupt
/// video, or one with zero frames.
///
/// Frame counts: container metadata can be wrong, so the constructor counts
/// the frames FFmpeg actually delivers (one extra decode pass, then reopens)
/// and GIF frames by parsing (every frame's LZW data is checked once). A video whose frames
/// cannot all be decoded therefore reports the decodable count (and
/// info().warning says so); an MP4/MOV with fewer than half the frames its
/// sample table lists is refused as truncated.
/// FrameCounting::Container skips the counting pass for MP4/MOV/M4V, whose
/// sample table lists the frames: frameCount is the table's count, and the
/// pass's checks happen while reading instead — a read that fails before that
/// count throws the same "truncated or corrupt video" error when fewer than
/// half the frames decode (else lowers frameCount and says so in warning),
/// and the variable-frame-rate warning appears once a whole pass was read.
/// Other formats are counted as above.
enum class FrameCounting { Exact, Container };

class VideoReader {
 public:
  explicit VideoReader(const std::string& path, const VideoLimits& limits = videoLimitDefaults(),
                       FrameCounting counting = FrameCounting::Exact);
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

/// Reads frame 0 only (without counting frames). Also accepts a still image
/// (PNG/JPEG/WebP/BMP), returned as BGR composited over white.
cv::Mat readFirstFrame(const std::string& path);

/// Whether readFirstFrame takes `path` as a still image (by its extension:
/// PNG/JPEG/WebP/BMP, not a folder) rather than as a video.
bool isStillImagePath(const std::string& path);

/// Output format from the path: ".mp4", ".gif", ".webm" (any case), or (no
/// extension / existing directory) a PNG sequence folder.
enum class VideoFormat { Mp4, Gif, WebM, PngSequence };
/// Throws InputError for an unsupported extension.
VideoFormat videoFormatFromPath(const std::string& path);

struct VideoWriteOptions {
  double fps = 24;
  /// Background used where frames are transparent for formats without alpha
  /// (MP4), and for GIF/WebM/PNG when transparent == false. BGR.
  cv::Scalar background = cv::Scalar(255, 255, 255);
  /// Keep transparency (GIF: one transparent palette index, pixels with
  /// alpha < 128; WebM: VP9 alpha; PNG: alpha channel). Ignored for MP4.
  bool transparent = true;
  int crf = 20;  ///< quality for MP4 (H.264, 0-51) and WebM (VP9, 0-63); lower is better
  /// Faster encoder settings (x264 preset veryfast instead of medium; VP9
  /// realtime at cpu-used 8 instead of good at 4): larger files, sooner.
  bool fast = false;
};

/// Writes frames (CV_8UC4 BGRA, all the same size; CV_8UC3 BGR is taken as
/// opaque) to a video file or PNG folder, under a temporary name in the
/// target folder; close() finishes the file and renames it onto the final
/// path. Destroying an unclosed writer removes the temporary output. MP4
/// frames are padded to even dimensions with the background colour.
/// GIF frames are kept (compressed) in memory until close() builds one
/// palette for the whole clip. A PNG sequence refuses an existing folder that
/// holds anything but frame_*.png files (it replaces the folder on close()).
/// GIF and PNG outputs are deterministic (same frames, same bytes).
/// Throws InputError (naming the output path) on any failure; a missing
/// ffmpeg program gives a message that says to run scripts/setup.sh.
class VideoWriter {
 public:
  VideoWriter(const std::string& path, int width, int height, const VideoWriteOptions& options = {});
  /// The size is taken from the first frame. MP4/WebM start ffmpeg at once,
  /// so its start-up overlaps whatever the caller does before the frames.
  VideoWriter(const std::string& path, const VideoWriteOptions& options);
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

/// Full path of an executable found on PATH, or "" when there is none.
std::string findProgram(const std::string& name);

}  // namespace sketchanim
