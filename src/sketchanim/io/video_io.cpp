#include "sketchanim/io/video_io.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"
#include "sketchanim/io/run_guard.h"
#include "sketchanim/io/gif.h"
#include "sketchanim/io/image_io.h"

extern char** environ;

namespace sketchanim {
namespace fs = std::filesystem;

namespace {

std::string lowerExt(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  if (!e.empty() && e[0] == '.') e.erase(0, 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

bool isImageExt(const std::string& ext) {
  return ext == "png" || ext == "jpg" || ext == "jpeg" || ext == "webp" || ext == "bmp";
}

std::string firstBytes(const std::string& path, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string s(n, '\0');
  in.read(s.data(), std::streamsize(n));
  s.resize(std::size_t(in.gcount()));
  return s;
}

/// Composites BGRA over white into BGR.
void bgraToBgrOverWhite(const cv::Mat& bgra, cv::Mat& bgr) {
  bgr.create(bgra.size(), CV_8UC3);
  for (int y = 0; y < bgra.rows; ++y) {
    const cv::Vec4b* s = bgra.ptr<cv::Vec4b>(y);
    cv::Vec3b* d = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < bgra.cols; ++x) {
      int a = s[x][3];
      for (int c = 0; c < 3; ++c) d[x][c] = uchar((s[x][c] * a + 255 * (255 - a) + 127) / 255);
    }
  }
}

/// The last run of digits in a file name's stem, or -1.
long long frameNumber(const std::string& stem) {
  long long value = -1;
  std::size_t i = stem.size();
  while (i > 0 && !std::isdigit(static_cast<unsigned char>(stem[i - 1]))) --i;
  std::size_t end = i;
  while (i > 0 && std::isdigit(static_cast<unsigned char>(stem[i - 1]))) --i;
  if (end > i) {
    std::string digits = stem.substr(i, std::min<std::size_t>(end - i, 18));
    value = std::stoll(digits);
  }
  return value;
}

void checkVideoLimits(const std::string& path, int w, int h, const VideoLimits& limits) {
  if (w <= 0 || h <= 0) throw inputError(path, "video has no pixels (" + std::to_string(w) + "x" + std::to_string(h) + ")");
  if (w > limits.maxSide || h > limits.maxSide)
    throw inputError(path, "video is " + std::to_string(w) + "x" + std::to_string(h) + ", larger than the limit of " +
                               std::to_string(limits.maxSide) + " pixels per side (--max-video-side raises it)");
}

/// Intervals between frame timestamps, to notice a variable frame rate: the
/// stages take frames as evenly spaced, so such a video plays at a changed speed.
struct FrameSteps {
  double prevMs = -1, minStep = 1e300, maxStep = 0;
  void add(double ms) {
    if (std::isfinite(ms) && prevMs >= 0 && ms > prevMs) {
      minStep = std::min(minStep, ms - prevMs);
      maxStep = std::max(maxStep, ms - prevMs);
    }
    if (std::isfinite(ms)) prevMs = ms;
  }
  /// The warning, or "" for a constant rate.
  std::string warning(double fps) const {
    if (!(maxStep > 0 && maxStep > 1.5 * minStep && maxStep - minStep > 5)) return "";
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "variable frame rate (frames %.0f to %.0f ms apart); frames are used as evenly spaced at %.3g fps",
                  minStep, maxStep, fps);
    return buf;
  }
};

std::string countMismatch(long long header, int decoded) {
  return "the header says " + std::to_string(header) + " frames but " + std::to_string(decoded) + " can be decoded";
}

}  // namespace

// ----------------------------------------------------------------- reader --

struct VideoReader::Impl {
  enum class Kind { Capture, Gif, Folder } kind = Kind::Capture;
  std::string path;
  VideoInfo info;
  VideoLimits limits;
  int pos = 0;
  // Capture
  cv::VideoCapture cap;
  // FrameCounting::Container on an MP4/MOV: the sample table's count is used
  // and the checks of the counting pass are made while reading instead.
  bool checkWhileReading = false;
  int headerCount = 0;
  FrameSteps steps;
  // GIF
  std::unique_ptr<gif::GifDecoder> gifDec;
  cv::Mat bgraTmp;
  // Folder
  std::vector<std::string> files;

  void openCapture() {
    // FFmpeg's own log lines ("moov atom not found") would duplicate our
    // one-line InputError; keep them quiet unless the user asked for a level.
    static std::once_flag quiet;
    std::call_once(quiet, [] { ::setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0); });
    cap.release();
    bool ok = false;
    try {
      ok = cap.open(path, cv::CAP_FFMPEG);
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok || !cap.isOpened())
      throw inputError(path, "cannot open as a video (not a supported format, corrupt or truncated)");
  }

  void open(bool countExactly, bool containerCountWhenExact = false) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw inputError(path, "file not found");
    if (fs::is_directory(path, ec)) {
      openFolder();
      return;
    }
    if (fs::file_size(path, ec) == 0) throw inputError(path, "file is empty");
    std::string magic = firstBytes(path, 6);
    if (magic == "GIF87a" || magic == "GIF89a") {
      kind = Kind::Gif;
      std::string bytes = readTextFile(path, std::size_t(1) << 30);
      gifDec = std::make_unique<gif::GifDecoder>(std::move(bytes), path, limits.maxSide, limits.maxFrames, countExactly);
      info.width = gifDec->width();
      info.height = gifDec->height();
      info.fps = gifDec->fps();
      info.frameCount = gifDec->frameCount();
      info.format = "gif";
      return;
    }
    kind = Kind::Capture;
    info.format = lowerExt(path);
    openCapture();
    info.width = int(cap.get(cv::CAP_PROP_FRAME_WIDTH));
    info.height = int(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
    info.fps = cap.get(cv::CAP_PROP_FPS);
    if (!(info.fps > 0 && info.fps < 1000)) info.fps = 24;
    checkVideoLimits(path, info.width, info.height, limits);
    double meta = cap.get(cv::CAP_PROP_FRAME_COUNT);
    if (!countExactly) {
      info.frameCount = meta > 0 ? int(std::min(meta, 1e9)) : 0;
      return;
    }
    const bool sampleTable = info.format == "mp4" || info.format == "mov" || info.format == "m4v";
    if (containerCountWhenExact && sampleTable && meta >= 1 && meta <= 1e9) {
      headerCount = int(std::llround(meta));
      if (headerCount > limits.maxFrames)
        throw inputError(path, "video has more than " + std::to_string(limits.maxFrames) +
                                   " frames (the limit; --max-video-frames raises it)");
      info.frameCount = headerCount;
      checkWhileReading = true;
      return;
    }
    int n = 0;
    FrameSteps counted;
    try {
      while (cap.grab()) {
        if (++n > limits.maxFrames)
          throw inputError(path, "video has more than " + std::to_string(limits.maxFrames) +
                                     " frames (the limit; --max-video-frames raises it)");
        counted.add(cap.get(cv::CAP_PROP_POS_MSEC));
      }
    } catch (const cv::Exception&) {
      // Count what could be decoded.
    }
    info.warning = counted.warning(info.fps);
    if (n == 0) throw inputError(path, "video has no frames that can be decoded (empty, corrupt or truncated)");
    info.frameCount = n;
    if (meta > 0 && std::llround(meta) != n) {
      if (!info.warning.empty()) info.warning += "; ";
      info.warning += countMismatch(std::llround(meta), n);
      // MP4/MOV sample tables give the exact count: far fewer decodable
      // frames means the file was cut off.
      if (sampleTable && n < meta / 2)
        throw inputError(path, "truncated or corrupt video (" + countMismatch(std::llround(meta), n) + ")");
    }
    openCapture();
  }

  /// FrameCounting::Container: a read that failed before the header's count
  /// (decoded frames so far: pos). Far fewer frames than the sample table
  /// lists is a cut-off file, as in the counting pass; otherwise the count is
  /// lowered and said.
  void endedEarly() {
    if (pos == 0) throw inputError(path, "video has no frames that can be decoded (empty, corrupt or truncated)");
    if (pos < headerCount / 2.0)
      throw inputError(path, "truncated or corrupt video (" + countMismatch(headerCount, pos) + ")");
    if (info.warning.find("the header says") == std::string::npos)
      info.warning += (info.warning.empty() ? "" : "; ") + countMismatch(headerCount, pos);
    info.frameCount = pos;
  }

  void openFolder() {
    kind = Kind::Folder;
    info.format = "frames";
    struct Entry {
      long long number;
      std::string name;
    };
    std::vector<Entry> entries;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(path, ec)) {
      std::string name = e.path().filename().string();
      if (name.empty() || name[0] == '.') continue;
      if (!e.is_regular_file(ec) || !isImageExt(lowerExt(name))) continue;
      long long num = frameNumber(e.path().stem().string());
      if (num < 0) throw inputError(e.path().string(), "frame file name has no frame number");
      entries.push_back({num, name});
    }
    if (ec) throw inputError(path, "cannot list the folder: " + ec.message());
    if (entries.empty()) throw inputError(path, "folder has no PNG/JPEG frames (expected files like frame_00000.png)");
    std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
      return a.number != b.number ? a.number < b.number : a.name < b.name;
    });
    if (int(entries.size()) > limits.maxFrames)
      throw inputError(path, "folder has " + std::to_string(entries.size()) + " frames, more than the limit of " +
                                 std::to_string(limits.maxFrames) + " (--max-video-frames raises it)");
    for (const auto& e : entries) files.push_back((fs::path(path) / e.name).string());
    ImageHeader h = readImageHeader(files[0]);
    checkVideoLimits(files[0], h.width, h.height, limits);
    info.width = h.width;
    info.height = h.height;
    info.fps = kFrameFolderFps;
    info.frameCount = int(files.size());
  }

  bool read(cv::Mat& bgr) {
    switch (kind) {
      case Kind::Capture: {
        if (pos >= info.frameCount && info.frameCount > 0) return false;
        bool ok = false;
        try {
          ok = cap.read(bgr);
        } catch (const cv::Exception& e) {
          throw inputError(path, "cannot decode frame " + std::to_string(pos));
        }
        if (!ok || bgr.empty()) {
          if (checkWhileReading) endedEarly();
          return false;
        }
        if (checkWhileReading) {
          steps.add(cap.get(cv::CAP_PROP_POS_MSEC));
          // A whole pass read: the variable-frame-rate check of the counting pass.
          if (pos + 1 == info.frameCount && info.warning.find("variable frame rate") == std::string::npos) {
            std::string vfr = steps.warning(info.fps);
            if (!vfr.empty()) info.warning = vfr + (info.warning.empty() ? "" : "; " + info.warning);
          }
        }
        if (bgr.type() != CV_8UC3) {
          if (bgr.channels() == 1) cv::cvtColor(bgr, bgr, cv::COLOR_GRAY2BGR);
          else if (bgr.channels() == 4) cv::cvtColor(bgr, bgr, cv::COLOR_BGRA2BGR);
        }
        ++pos;
        return true;
      }
      case Kind::Gif: {
        if (!gifDec->next(bgraTmp)) return false;
        bgraToBgrOverWhite(bgraTmp, bgr);
        ++pos;
        return true;
      }
      case Kind::Folder: {
        if (pos >= int(files.size())) return false;
        const std::string& f = files[std::size_t(pos)];
        LoadedImage img = loadImage(f);
        if (img.bgra.cols != info.width || img.bgra.rows != info.height)
          throw inputError(f, "frame is " + std::to_string(img.bgra.cols) + "x" + std::to_string(img.bgra.rows) +
                                  " but the first frame is " + std::to_string(info.width) + "x" +
                                  std::to_string(info.height));
        bgraToBgrOverWhite(img.bgra, bgr);
        ++pos;
        return true;
      }
    }
    return false;
  }

  void rewind() {
    pos = 0;
    steps = FrameSteps{};
    if (kind == Kind::Capture) openCapture();
    if (kind == Kind::Gif) gifDec->rewind();
  }
};

VideoReader::VideoReader(const std::string& path, const VideoLimits& limits, FrameCounting counting)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->limits = limits;
  impl_->open(true, counting == FrameCounting::Container);
}
VideoReader::~VideoReader() = default;
const VideoInfo& VideoReader::info() const { return impl_->info; }
const std::string& VideoReader::path() const { return impl_->path; }
bool VideoReader::read(cv::Mat& bgr) { return impl_->read(bgr); }
int VideoReader::position() const { return impl_->pos; }
void VideoReader::rewind() { impl_->rewind(); }

bool isStillImagePath(const std::string& path) {
  std::error_code ec;
  return !fs::is_directory(path, ec) && isImageExt(lowerExt(path));
}

cv::Mat readFirstFrame(const std::string& path) {
  if (isStillImagePath(path)) {
    LoadedImage img = loadImage(path);
    cv::Mat bgr;
    bgraToBgrOverWhite(img.bgra, bgr);
    return bgr;
  }
  VideoReader::Impl r;
  r.path = path;
  r.open(false);
  cv::Mat bgr;
  if (!r.read(bgr)) throw inputError(path, "video has no frames that can be decoded (empty, corrupt or truncated)");
  return bgr;
}

// ----------------------------------------------------------------- writer --

VideoFormat videoFormatFromPath(const std::string& path) {
  std::error_code ec;
  std::string p = path;
  while (p.size() > 1 && p.back() == '/') p.pop_back();
  if (fs::is_directory(p, ec)) return VideoFormat::PngSequence;
  std::string ext = lowerExt(p);
  if (ext.empty()) return VideoFormat::PngSequence;
  if (ext == "mp4") return VideoFormat::Mp4;
  if (ext == "gif") return VideoFormat::Gif;
  if (ext == "webm") return VideoFormat::WebM;
  throw inputError(path, "unsupported output format '." + ext +
                             "'; use .mp4, .gif, .webm, or a folder name (no extension) for PNG frames");
}

std::string findProgram(const std::string& name) {
  const char* env = std::getenv("PATH");
  std::string pathEnv = env ? env : "/usr/local/bin:/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= pathEnv.size()) {
    std::size_t end = pathEnv.find(':', start);
    if (end == std::string::npos) end = pathEnv.size();
    std::string dir = pathEnv.substr(start, end - start);
    if (dir.empty()) dir = ".";
    std::string full = dir + "/" + name;
    struct stat st {};
    if (::stat(full.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(full.c_str(), X_OK) == 0) return full;
    start = end + 1;
  }
  return "";
}

namespace {

/// The ffmpeg program fed raw frames on its standard input (a socket, so a
/// dead encoder gives an error instead of SIGPIPE).
class FfmpegProcess {
 public:
  FfmpegProcess(const std::string& outPath, const std::vector<std::string>& args) : outPath_(outPath) {
    std::string exe = findProgram("ffmpeg");
    if (exe.empty())
      throw inputError(outPath, "the ffmpeg program is needed to write this format but was not found on PATH; "
                                "run scripts/setup.sh to install it");
    log_ = std::tmpfile();
    if (!log_) throw inputError(outPath, std::string("cannot create a log file: ") + std::strerror(errno));
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
      throw inputError(outPath, std::string("cannot create a pipe: ") + std::strerror(errno));
    std::vector<std::string> argvStore{exe};
    argvStore.insert(argvStore.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argvStore) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, sv[1], 0);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fileno(log_), 2);
    // ffmpeg starts with no signal blocked and the default dispositions (the
    // CLI blocks SIGINT/SIGTERM/SIGHUP for its interrupt thread), and is
    // registered so an interrupted run stops it (run_guard.h).
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    sigset_t none, defaults;
    sigemptyset(&none);
    sigemptyset(&defaults);
    for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) sigaddset(&defaults, sig);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    int rc = 0;
    spawnRegisteredChild([&]() -> pid_t {
      rc = posix_spawn(&pid_, exe.c_str(), &actions, &attr, argv.data(), environ);
      return rc == 0 ? pid_ : -1;
    });
    posix_spawnattr_destroy(&attr);
    posix_spawn_file_actions_destroy(&actions);
    ::close(sv[1]);
    if (rc != 0) {
      ::close(sv[0]);
      pid_ = -1;
      throw inputError(outPath, "cannot start " + exe + ": " + std::strerror(rc));
    }
    fd_ = sv[0];
  }

  ~FfmpegProcess() {
    if (fd_ >= 0) ::close(fd_);
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
      unregisterChild(pid_);
    }
    if (log_) std::fclose(log_);
  }

  void write(const void* data, std::size_t n) {
    const char* p = static_cast<const char*>(data);
    while (n > 0) {
      ssize_t k = ::send(fd_, p, n, MSG_NOSIGNAL);
      if (k < 0) {
        if (errno == EINTR) continue;
        int err = errno;
        finishQuietly();
        throw inputError(outPath_, "ffmpeg stopped accepting frames (" + std::string(std::strerror(err)) + ")" +
                                       lastLogLine());
      }
      p += k;
      n -= std::size_t(k);
    }
  }

  /// Closes the input and waits; throws when ffmpeg failed. ffmpeg (5.1)
  /// exits 0 even when it could not write its output ("Error writing trailer
  /// ...: File too large"), so any line in its log (it runs at -loglevel
  /// error) counts as a failure too.
  void finish() {
    int status = finishQuietly();
    std::string last = lastLogLine();
    if (!(WIFEXITED(status) && WEXITSTATUS(status) == 0) || !last.empty()) {
      bool full = last.find("File too large") != std::string::npos || last.find("No space") != std::string::npos ||
                  last.find("Disk quota") != std::string::npos;
      throw inputError(outPath_, std::string(full ? "write failed (disk full?)" : "ffmpeg failed to encode the video") +
                                     last);
    }
  }

 private:
  int finishQuietly() {
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
    int status = 0;
    if (pid_ > 0) {
      while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
      }
      unregisterChild(pid_);
      pid_ = -1;
    }
    return status;
  }

  std::string lastLogLine() {
    if (!log_) return "";
    std::fflush(log_);
    std::rewind(log_);
    std::string all;
    char buf[4096];
    std::size_t k;
    while ((k = std::fread(buf, 1, sizeof buf, log_)) > 0) all.append(buf, k);
    while (!all.empty() && (all.back() == '\n' || all.back() == '\r' || all.back() == ' ')) all.pop_back();
    std::size_t nl = all.find_last_of('\n');
    std::string last = nl == std::string::npos ? all : all.substr(nl + 1);
    return last.empty() ? "" : ": " + last;
  }

  std::string outPath_;
  pid_t pid_ = -1;
  int fd_ = -1;
  std::FILE* log_ = nullptr;
};

std::string fpsArg(double fps) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", fps);
  return buf;
}

}  // namespace

struct VideoWriter::Impl {
  std::string path;  // final path as given (trailing '/' removed)
  VideoFormat format = VideoFormat::Mp4;
  int width = 0, height = 0;
  VideoWriteOptions opt;
  int frames = 0;
  bool closed = false;
  std::unique_ptr<AtomicOutput> out;
  std::unique_ptr<FfmpegProcess> ff;
  std::unique_ptr<gif::GifEncoder> gifEnc;
  int padW = 0, padH = 0;
  bool ffAlpha = false;
  std::vector<uchar> rowBuf;
  long long gifTimeCs = 0;

  /// Creates the output under its temporary name and, for MP4/WebM, starts
  /// ffmpeg, which reads PAM frames (each carries its size), so this can run
  /// before the frame size is known and ffmpeg's start-up overlaps the
  /// caller's work. The GIF encoder starts at the first frame (sizeKnown).
  void start() {
    if (format == VideoFormat::PngSequence) {
      std::error_code ec;
      if (fs::exists(path, ec)) {
        if (!fs::is_directory(path, ec)) throw inputError(path, "exists and is not a folder");
        for (const auto& e : fs::directory_iterator(path, ec)) {
          std::string n = e.path().filename().string();
          if (!(n.rfind("frame_", 0) == 0 && lowerExt(n) == "png"))
            throw inputError(path, "folder exists and holds other files (" + n +
                                       "); choose a new or empty folder for the PNG frames");
        }
      }
      out = std::make_unique<AtomicOutput>(path, OutputKind::Folder);
      return;
    }
    out = std::make_unique<AtomicOutput>(path);
    if (format == VideoFormat::Gif) return;
    std::string target = "file:" + out->tempPath();
    std::vector<std::string> args{"-hide_banner", "-loglevel", "error", "-nostats", "-f",
                                  "pam_pipe", "-framerate", fpsArg(opt.fps), "-i", "pipe:0", "-an"};
    if (format == VideoFormat::Mp4) {
      ffAlpha = false;
      args.insert(args.end(), {"-c:v", "libx264", "-preset", opt.fast ? "veryfast" : "medium", "-crf", std::to_string(std::clamp(opt.crf, 0, 51)),
                               "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4", "-y", target});
    } else {  // WebM
      ffAlpha = opt.transparent;
      args.insert(args.end(), {"-c:v", "libvpx-vp9", "-pix_fmt", ffAlpha ? "yuva420p" : "yuv420p", "-crf",
                               std::to_string(std::clamp(opt.crf, 0, 63)), "-b:v", "0", "-deadline", opt.fast ? "realtime" : "good",
                               "-cpu-used", opt.fast ? "8" : "4", "-row-mt", "1", "-auto-alt-ref", "0", "-f", "webm", "-y", target});
    }
    ff = std::make_unique<FfmpegProcess>(path, args);
  }

  /// The frame size, known from the constructor or from the first frame.
  void setSize(int w, int h) {
    if (w <= 0 || h <= 0 || w > 16384 || h > 16384)
      throw inputError(path, "bad output size " + std::to_string(w) + "x" + std::to_string(h));
    width = w;
    height = h;
    // MP4 (4:2:0) needs even dimensions: padded with the background colour.
    padW = format == VideoFormat::Mp4 ? width + (width & 1) : width;
    padH = format == VideoFormat::Mp4 ? height + (height & 1) : height;
    if (format == VideoFormat::Gif) {
      gif::EncodeOptions go;
      go.transparent = opt.transparent;
      go.background = opt.background;
      gifEnc = std::make_unique<gif::GifEncoder>(width, height, go);
    }
  }

  /// BGRA (or BGR) -> one PAM frame for ffmpeg (RGB or RGB_ALPHA): padded,
  /// composited over the background unless alpha is kept.
  void feed(const cv::Mat& f) {
    int ch = ffAlpha ? 4 : 3;
    char header[128];
    const int headerLen = std::snprintf(header, sizeof header, "P7\nWIDTH %d\nHEIGHT %d\nDEPTH %d\nMAXVAL 255\nTUPLTYPE %s\nENDHDR\n",
                                        padW, padH, ch, ffAlpha ? "RGB_ALPHA" : "RGB");
    ff->write(reinterpret_cast<const uchar*>(header), static_cast<std::size_t>(headerLen));
    rowBuf.assign(std::size_t(padW) * std::size_t(padH) * std::size_t(ch), 0);
    const double bg[3] = {opt.background[0], opt.background[1], opt.background[2]};
    for (int y = 0; y < padH; ++y) {
      uchar* d = rowBuf.data() + std::size_t(y) * std::size_t(padW) * std::size_t(ch);
      int sy = std::min(y, height - 1);
      for (int x = 0; x < padW; ++x, d += ch) {
        bool pad = x >= width || y >= height;
        int sx = std::min(x, width - 1);
        int b, g, r, a;
        if (f.channels() == 4) {
          const cv::Vec4b& v = f.at<cv::Vec4b>(sy, sx);
          b = v[0], g = v[1], r = v[2], a = v[3];
        } else {
          const cv::Vec3b& v = f.at<cv::Vec3b>(sy, sx);
          b = v[0], g = v[1], r = v[2], a = 255;
        }
        if (pad) a = 0;
        if (ffAlpha) {
          d[0] = uchar(r), d[1] = uchar(g), d[2] = uchar(b), d[3] = uchar(a);
        } else {
          d[0] = uchar((r * a + bg[2] * (255 - a) + 127) / 255);
          d[1] = uchar((g * a + bg[1] * (255 - a) + 127) / 255);
          d[2] = uchar((b * a + bg[0] * (255 - a) + 127) / 255);
        }
      }
    }
    ff->write(rowBuf.data(), rowBuf.size());
  }

  void write(const cv::Mat& f) {
    if (closed) throw inputError(path, "write() after close()");
    if (width == 0) setSize(f.cols, f.rows);
    if (f.cols != width || f.rows != height || f.depth() != CV_8U || (f.channels() != 4 && f.channels() != 3))
      throw inputError(path, "frame " + std::to_string(frames) + " is " + std::to_string(f.cols) + "x" +
                                 std::to_string(f.rows) + " with " + std::to_string(f.channels()) +
                                 " channels; the writer expects " + std::to_string(width) + "x" +
                                 std::to_string(height) + " 8-bit BGRA");
    switch (format) {
      case VideoFormat::Mp4:
      case VideoFormat::WebM: feed(f); break;
      case VideoFormat::Gif: {
        long long t = std::llround(double(frames + 1) * 100.0 / opt.fps);
        int dcs = int(std::max<long long>(2, t - gifTimeCs));
        gifTimeCs += dcs;
        gifEnc->add(f, dcs);
        break;
      }
      case VideoFormat::PngSequence: {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%05d.png", frames);
        cv::Mat img = f;
        if (!opt.transparent) {
          cv::Mat bgr(f.size(), CV_8UC3);
          const double bg[3] = {opt.background[0], opt.background[1], opt.background[2]};
          for (int y = 0; y < f.rows; ++y)
            for (int x = 0; x < f.cols; ++x) {
              int a = f.channels() == 4 ? f.at<cv::Vec4b>(y, x)[3] : 255;
              const uchar* s = f.ptr<uchar>(y) + std::size_t(x) * std::size_t(f.channels());
              for (int c = 0; c < 3; ++c) bgr.at<cv::Vec3b>(y, x)[c] = uchar((s[c] * a + bg[c] * (255 - a) + 127) / 255);
            }
          img = bgr;
        }
        std::vector<uchar> bytes;
        if (!cv::imencode(".png", img, bytes, {cv::IMWRITE_PNG_COMPRESSION, 3}))
          throw inputError(path, "PNG encoding failed");
        std::string file = (fs::path(out->tempPath()) / name).string();
        std::FILE* fp = std::fopen(file.c_str(), "wb");
        if (!fp) throw inputError(path, std::string("cannot write a frame: ") + std::strerror(errno));
        bool ok = std::fwrite(bytes.data(), 1, bytes.size(), fp) == bytes.size();
        ok = (std::fclose(fp) == 0) && ok;
        if (!ok) throw inputError(path, "cannot write a frame (disk full?)");
        break;
      }
    }
    ++frames;
  }

  void close() {
    if (closed) return;
    closed = true;
    if (frames == 0) throw inputError(path, "no frames were written");
    if (format == VideoFormat::Gif) {
      std::string bytes = gifEnc->finish();
      gifEnc.reset();
      std::FILE* fp = std::fopen(out->tempPath().c_str(), "wb");
      if (!fp) throw inputError(path, std::string("cannot write: ") + std::strerror(errno));
      bool ok = std::fwrite(bytes.data(), 1, bytes.size(), fp) == bytes.size();
      ok = (std::fclose(fp) == 0) && ok;
      if (!ok) throw inputError(path, "write failed (disk full?)");
    } else if (ff) {
      ff->finish();
      ff.reset();
    }
    out->commit();
  }
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, const VideoWriteOptions& options)
    : VideoWriter(path, options) {
  impl_->setSize(width, height);
}

VideoWriter::VideoWriter(const std::string& path, const VideoWriteOptions& options)
    : impl_(std::make_unique<Impl>()) {
  const std::string p = withoutTrailingSlash(path);
  impl_->path = p;
  impl_->format = videoFormatFromPath(p);
  if (!(options.fps > 0 && options.fps <= 1000)) throw inputError(p, "bad frame rate " + std::to_string(options.fps));
  impl_->opt = options;
  checkOutputPath(p, {});
  impl_->start();
}

VideoWriter::~VideoWriter() = default;  // unclosed: ffmpeg killed, temporary removed
void VideoWriter::write(const cv::Mat& bgra) { impl_->write(bgra); }
void VideoWriter::close() { impl_->close(); }
int VideoWriter::framesWritten() const { return impl_->frames; }

VideoLimits& videoLimitDefaults() {
  static VideoLimits limits;
  return limits;
}

}  // namespace sketchanim
