// Video input/output: round trips for every output format, GIF decoding of
// hand-made files (disposal, interlace, transparency, delays), refusal of
// broken inputs, temporary-name behaviour, frame folders.
#include "sketchanim/io/video_io.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sketchanim/core/error.h"
#include "sketchanim/io/gif.h"
#include "sketchanim/io/image_io.h"
#include "test_util.h"

extern char** environ;

namespace sketchanim {
namespace {
namespace fs = std::filesystem;
using testing::freshTempDir;
using testing::listDir;
using testing::readFile;
using testing::writeFile;

constexpr int kFrames = 30;

/// The colour of the opaque part of frame i (BGR).
cv::Vec3b frameColour(int i) { return cv::Vec3b(uchar(20 + 7 * i), uchar(200 - 5 * i), uchar(60 + 3 * i)); }

/// Frame i: opaque colour on the left 3/4, fully transparent right quarter.
cv::Mat syntheticFrame(int i, int w, int h) {
  cv::Mat f(h, w, CV_8UC4, cv::Scalar(0, 0, 0, 0));
  cv::Vec3b c = frameColour(i);
  f(cv::Rect(0, 0, w * 3 / 4, h)).setTo(cv::Scalar(c[0], c[1], c[2], 255));
  return f;
}

void writeClip(const std::string& path, int w, int h, const VideoWriteOptions& opt = {}) {
  VideoWriter writer(path, w, h, opt);
  for (int i = 0; i < kFrames; ++i) writer.write(syntheticFrame(i, w, h));
  EXPECT_EQ(writer.framesWritten(), kFrames);
  writer.close();
}

/// Mean BGR over the opaque region (well inside it, away from chroma edges).
cv::Scalar opaqueMean(const cv::Mat& bgr, int w, int h) {
  return cv::mean(bgr(cv::Rect(2, 2, w * 3 / 4 - 6, h - 4)));
}

double maxDiff(const cv::Scalar& a, cv::Vec3b b) {
  double d = 0;
  for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(a[c] - b[c]));
  return d;
}

/// Checks frame count, size and the mean colour of every frame.
void checkRoundTrip(const std::string& path, int w, int h, int expectW, int expectH, double tol) {
  VideoReader r(path);
  EXPECT_EQ(r.info().frameCount, kFrames);
  EXPECT_EQ(r.info().width, expectW);
  EXPECT_EQ(r.info().height, expectH);
  cv::Mat bgr;
  int n = 0;
  while (r.read(bgr)) {
    ASSERT_EQ(bgr.type(), CV_8UC3);
    EXPECT_LE(maxDiff(opaqueMean(bgr, w, h), frameColour(n)), tol) << path << " frame " << n;
    ++n;
  }
  EXPECT_EQ(n, kFrames);
  EXPECT_EQ(r.position(), kFrames);
  r.rewind();
  EXPECT_EQ(r.position(), 0);
  ASSERT_TRUE(r.read(bgr));
  EXPECT_LE(maxDiff(opaqueMean(bgr, w, h), frameColour(0)), tol);
}

bool haveFfmpeg() { return !findProgram("ffmpeg").empty(); }

/// Runs a program with an argument vector (no shell); returns its exit code.
int run(const std::vector<std::string>& args) {
  std::vector<std::string> store = args;
  std::vector<char*> argv;
  for (auto& a : store) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid;
  int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

// ------------------------------------------------------------ round trips --

TEST(VideoIo, Mp4RoundTripPadsToEven) {
  if (!haveFfmpeg()) GTEST_SKIP() << "ffmpeg not installed";
  auto dir = freshTempDir();
  std::string p = (dir / "clip.mp4").string();
  writeClip(p, 63, 47);
  checkRoundTrip(p, 63, 47, 64, 48, 6.0);
  // MP4 has no alpha: the transparent quarter shows the white background.
  VideoReader r(p);
  cv::Mat bgr;
  ASSERT_TRUE(r.read(bgr));
  cv::Scalar m = cv::mean(bgr(cv::Rect(52, 4, 8, 40)));
  EXPECT_GT(m[0], 240);
  EXPECT_GT(m[1], 240);
  EXPECT_GT(m[2], 240);
  EXPECT_NEAR(r.info().fps, 24.0, 1e-6);
  EXPECT_EQ(r.info().format, "mp4");
}

TEST(VideoIo, WriterStartedBeforeTheSizeTakesItFromTheFirstFrame) {
  // ffmpeg starts at construction (it reads PAM frames, which carry their
  // size); GIF and PNG outputs size themselves at the first frame.
  auto dir = freshTempDir();
  for (std::string name : {"late.mp4", "late.webm", "late.gif", "lateframes"}) {
    if (name != "late.gif" && name != "lateframes" && !haveFfmpeg()) continue;
    const std::string p = (dir / name).string();
    VideoWriteOptions opt;
    opt.fps = 12;
    {
      VideoWriter w(p, opt);
      for (int i = 0; i < kFrames; ++i) w.write(syntheticFrame(i, 63, 47));
      // A frame of another size than the first is refused.
      EXPECT_NE(errorOf([&] { w.write(syntheticFrame(0, 40, 30)); }).find("63x47"), std::string::npos) << name;
      w.close();
    }
    const bool mp4 = name == "late.mp4";
    checkRoundTrip(p, 63, 47, mp4 ? 64 : 63, mp4 ? 48 : 47, name == "late.webm" || mp4 ? 6.0 : 1.0);
    if (name != "lateframes") {  // a folder has no rate
      EXPECT_NEAR(VideoReader(p).info().fps, 12.0, 1e-6) << name;
    }
  }
  // Started and then abandoned without a frame: nothing is left behind.
  {
    VideoWriter unused((dir / "never.mp4").string(), VideoWriteOptions{});
    EXPECT_NE(errorOf([&] { unused.close(); }).find("no frames"), std::string::npos);
  }
  for (const auto& n : listDir(dir)) EXPECT_EQ(n.rfind("late", 0), 0u) << "left behind: " << n;
}

TEST(VideoIo, GifRoundTripKeepsColoursAndTransparency) {
  auto dir = freshTempDir();
  std::string p = (dir / "clip.gif").string();
  VideoWriteOptions opt;
  opt.fps = 20;
  writeClip(p, 64, 48, opt);
  checkRoundTrip(p, 64, 48, 64, 48, 0.5);  // <= 255 colours: exact palette
  VideoReader r(p);
  EXPECT_NEAR(r.info().fps, 20.0, 1e-9);
  gif::GifDecoder dec(readFile(p), p);
  cv::Mat bgra;
  int n = 0;
  while (dec.next(bgra)) {
    EXPECT_EQ(bgra.at<cv::Vec4b>(10, 60)[3], 0) << "frame " << n;
    EXPECT_EQ(bgra.at<cv::Vec4b>(10, 10), cv::Vec4b(frameColour(n)[0], frameColour(n)[1], frameColour(n)[2], 255));
    ++n;
  }
  EXPECT_EQ(n, kFrames);
}

TEST(VideoIo, GifOpaqueUsesFrameDifferencesAndRoundTrips) {
  auto dir = freshTempDir();
  std::string p = (dir / "opaque.gif").string();
  VideoWriteOptions opt;
  opt.transparent = false;
  opt.background = cv::Scalar(0, 0, 255);  // red behind the transparent quarter
  writeClip(p, 64, 48, opt);
  checkRoundTrip(p, 64, 48, 64, 48, 0.5);
  gif::GifDecoder dec(readFile(p), p);
  cv::Mat bgra;
  while (dec.next(bgra)) EXPECT_EQ(bgra.at<cv::Vec4b>(10, 60), cv::Vec4b(0, 0, 255, 255));
}

TEST(VideoIo, WebmRoundTripKeepsAlpha) {
  if (!haveFfmpeg()) GTEST_SKIP() << "ffmpeg not installed";
  auto dir = freshTempDir();
  std::string p = (dir / "clip.webm").string();
  writeClip(p, 64, 48);
  checkRoundTrip(p, 64, 48, 64, 48, 6.0);
  // VideoReader gives BGR; decode with libvpx (which reads the alpha plane)
  // into raw BGRA to check the alpha survived.
  std::string raw = (dir / "frames.bgra").string();
  ASSERT_EQ(run({findProgram("ffmpeg"), "-v", "error", "-c:v", "libvpx-vp9", "-i", p, "-f", "rawvideo", "-pix_fmt",
                 "bgra", "-y", raw}),
            0);
  std::string bytes = readFile(raw);
  ASSERT_EQ(bytes.size(), std::size_t(kFrames) * 64 * 48 * 4);
  for (int i = 0; i < kFrames; i += 7) {
    cv::Mat f(48, 64, CV_8UC4, bytes.data() + std::size_t(i) * 64 * 48 * 4);
    EXPECT_LT(f.at<cv::Vec4b>(20, 60)[3], 16) << "frame " << i;
    EXPECT_GT(f.at<cv::Vec4b>(20, 20)[3], 240) << "frame " << i;
  }
}

TEST(VideoIo, PngSequenceRoundTripKeepsAlpha) {
  auto dir = freshTempDir();
  std::string p = (dir / "frames").string();
  writeClip(p, 64, 48);
  auto names = listDir(p);
  ASSERT_EQ(names.size(), std::size_t(kFrames));
  EXPECT_EQ(names.front(), "frame_00000.png");
  EXPECT_EQ(names.back(), "frame_00029.png");
  checkRoundTrip(p, 64, 48, 64, 48, 0.0);
  LoadedImage f = loadImage((fs::path(p) / "frame_00003.png").string());
  EXPECT_TRUE(f.hasAlpha);
  EXPECT_EQ(f.bgra.at<cv::Vec4b>(10, 60)[3], 0);
  EXPECT_EQ(f.bgra.at<cv::Vec4b>(10, 10)[3], 255);
  // Writing again into the same folder replaces the frames.
  writeClip(p + "/", 64, 48);
  EXPECT_EQ(listDir(p).size(), std::size_t(kFrames));
}

TEST(VideoIo, PngSequenceRefusesFolderWithOtherFiles) {
  auto dir = freshTempDir();
  fs::create_directories(dir / "mine");
  writeFile(dir / "mine" / "notes.txt", "keep me");
  std::string msg = errorOf([&] { VideoWriter w((dir / "mine").string(), 8, 8); });
  EXPECT_NE(msg.find("other files"), std::string::npos) << msg;
  EXPECT_EQ(readFile(dir / "mine" / "notes.txt"), "keep me");
}

TEST(VideoIo, GifAndPngOutputsAreDeterministic) {
  auto dir = freshTempDir();
  for (std::string name : {"a", "b"}) {
    writeClip((dir / (name + ".gif")).string(), 40, 30);
    writeClip((dir / name).string(), 40, 30);
  }
  EXPECT_EQ(readFile(dir / "a.gif"), readFile(dir / "b.gif"));
  EXPECT_EQ(readFile(dir / "a" / "frame_00007.png"), readFile(dir / "b" / "frame_00007.png"));
}

// A clip with thousands of colours goes through median cut and dithering.
TEST(VideoIo, GifMedianCutPaletteIsClose) {
  auto dir = freshTempDir();
  std::string p = (dir / "gradient.gif").string();
  const int w = 96, h = 64;
  std::vector<cv::Mat> frames;
  {
    VideoWriter wr(p, w, h);
    for (int i = 0; i < 8; ++i) {
      cv::Mat f(h, w, CV_8UC4);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) f.at<cv::Vec4b>(y, x) = cv::Vec4b(uchar(x * 255 / w), uchar(y * 255 / h), uchar(i * 30), 255);
      frames.push_back(f);
      wr.write(f);
    }
    wr.close();
  }
  gif::GifDecoder dec(readFile(p), p);
  ASSERT_EQ(dec.frameCount(), 8);
  cv::Mat bgra;
  for (int i = 0; dec.next(bgra); ++i) {
    cv::Mat a, b;
    cv::cvtColor(bgra, a, cv::COLOR_BGRA2BGR);
    cv::cvtColor(frames[std::size_t(i)], b, cv::COLOR_BGRA2BGR);
    // ~49k colours into 255: about 27 dB is the best a palette can do per
    // pixel; dithering trades some of it for local means (what the eye
    // sees after blurring) that stay close.
    EXPECT_GT(cv::PSNR(a, b), 21.0) << "frame " << i;
    cv::Mat ab, bb;
    cv::blur(a, ab, cv::Size(5, 5));
    cv::blur(b, bb, cv::Size(5, 5));
    EXPECT_GT(cv::PSNR(ab, bb), 28.0) << "frame " << i;
  }
}

// ------------------------------------------------------- hand-made GIFs --

/// Image data for a GIF with LZW min code size 2 written as literals only:
/// a clear code before every pair of pixels keeps the code width at 3 bits.
std::string literalLzw(const std::vector<int>& px) {
  std::string out(1, '\x02');
  std::string data;
  std::uint32_t acc = 0;
  int nbits = 0;
  auto put = [&](int code) {
    acc |= std::uint32_t(code) << nbits;
    nbits += 3;
    while (nbits >= 8) {
      data.push_back(char(acc & 0xFF));
      acc >>= 8;
      nbits -= 8;
    }
  };
  for (std::size_t i = 0; i < px.size(); ++i) {
    if (i % 2 == 0) put(4);
    put(px[i]);
  }
  put(5);
  if (nbits > 0) data.push_back(char(acc & 0xFF));
  for (std::size_t i = 0; i < data.size(); i += 255) {
    std::size_t n = std::min<std::size_t>(255, data.size() - i);
    out.push_back(char(n));
    out += data.substr(i, n);
  }
  out.push_back('\0');
  return out;
}

std::string u16(int v) { return std::string{char(v & 0xFF), char(v >> 8)}; }

/// Palette: 0 black, 1 red, 2 green, 3 blue.
std::string gifHeader(int w, int h) {
  std::string s = "GIF89a" + u16(w) + u16(h) + std::string{char(0x81), 0, 0};
  s += std::string("\x00\x00\x00\xFF\x00\x00\x00\xFF\x00\x00\x00\xFF", 12);
  return s;
}

std::string gifFrame(int x, int y, int w, int h, const std::vector<int>& px, int disposal, int delayCs, int transparent,
                     bool interlaced = false) {
  std::string s = "\x21\xF9\x04";
  s.push_back(char((disposal << 2) | (transparent >= 0 ? 1 : 0)));
  s += u16(delayCs);
  s.push_back(char(transparent >= 0 ? transparent : 0));
  s.push_back('\0');
  s += "\x2C" + u16(x) + u16(y) + u16(w) + u16(h);
  s.push_back(interlaced ? '\x40' : '\0');
  s += literalLzw(px);
  return s;
}

const cv::Vec4b kBlack(0, 0, 0, 255), kRed(0, 0, 255, 255), kGreen(0, 255, 0, 255), kBlue(255, 0, 0, 255),
    kClear(0, 0, 0, 0);

TEST(Gif, DecodesTheClassicOnePixelGif) {
  // The well-known 1x1 transparent GIF (43 bytes).
  std::string bytes("GIF89a\x01\x00\x01\x00\x80\x00\x00\x00\x00\x00\xff\xff\xff\x21\xf9\x04\x01\x00\x00\x00\x00"
                    "\x2c\x00\x00\x00\x00\x01\x00\x01\x00\x00\x02\x02\x44\x01\x00\x3b",
                    43);
  gif::GifDecoder dec(bytes, "pixel.gif");
  EXPECT_EQ(dec.width(), 1);
  EXPECT_EQ(dec.frameCount(), 1);
  cv::Mat f;
  ASSERT_TRUE(dec.next(f));
  EXPECT_EQ(f.at<cv::Vec4b>(0, 0)[3], 0);
  bytes[22] = '\0';  // no transparency flag: index 0 is black
  gif::GifDecoder dec2(bytes, "pixel.gif");
  ASSERT_TRUE(dec2.next(f));
  EXPECT_EQ(f.at<cv::Vec4b>(0, 0), kBlack);
}

TEST(Gif, DisposalMethodsAndTransparency) {
  // 4x2 screen. Frame 0: all red (keep). Frame 1: 2x1 green at (1,0), pixel
  // (2,0) transparent, disposal 3 (restore previous). Frame 2: blue at (0,1),
  // disposal 2 (clear to transparent). Frame 3: 1x1 green at (3,1), keep.
  std::string s = gifHeader(4, 2);
  s += gifFrame(0, 0, 4, 2, {1, 1, 1, 1, 1, 1, 1, 1}, 1, 10, -1);
  s += gifFrame(1, 0, 2, 1, {2, 0}, 3, 20, 0);
  s += gifFrame(0, 1, 1, 1, {3}, 2, 30, -1);
  s += gifFrame(3, 1, 1, 1, {2}, 1, 40, -1);
  s += ";";
  gif::GifDecoder dec(s, "disposal.gif");
  ASSERT_EQ(dec.frameCount(), 4);
  EXPECT_EQ(dec.delaysCs(), (std::vector<int>{10, 20, 30, 40}));
  EXPECT_NEAR(dec.fps(), 4.0, 1e-12);  // 4 frames in 1.0 s
  cv::Mat f;
  ASSERT_TRUE(dec.next(f));
  EXPECT_EQ(f.at<cv::Vec4b>(0, 1), kRed);
  ASSERT_TRUE(dec.next(f));
  EXPECT_EQ(f.at<cv::Vec4b>(0, 1), kGreen);
  EXPECT_EQ(f.at<cv::Vec4b>(0, 2), kRed);  // transparent pixel shows the frame below
  ASSERT_TRUE(dec.next(f));
  EXPECT_EQ(f.at<cv::Vec4b>(0, 1), kRed);  // frame 1 was restored away
  EXPECT_EQ(f.at<cv::Vec4b>(1, 0), kBlue);
  ASSERT_TRUE(dec.next(f));
  EXPECT_EQ(f.at<cv::Vec4b>(1, 0), kClear);  // frame 2 was cleared
  EXPECT_EQ(f.at<cv::Vec4b>(1, 3), kGreen);
  EXPECT_EQ(f.at<cv::Vec4b>(0, 0), kRed);
  EXPECT_FALSE(dec.next(f));
  dec.rewind();
  ASSERT_TRUE(dec.next(f));
  EXPECT_EQ(f.at<cv::Vec4b>(0, 1), kRed);
  EXPECT_EQ(f.at<cv::Vec4b>(1, 3), kRed);
}

TEST(Gif, Interlaced) {
  // 1x8 column stored in interlace order: rows 0,4 | 2,6 | 1,3,5,7.
  std::vector<int> rowColour = {1, 2, 3, 1, 2, 3, 1, 2};
  std::vector<int> stored;
  for (int r : {0, 4, 2, 6, 1, 3, 5, 7}) stored.push_back(rowColour[std::size_t(r)]);
  std::string s = gifHeader(1, 8) + gifFrame(0, 0, 1, 8, stored, 0, 10, -1, true) + ";";
  gif::GifDecoder dec(s, "interlaced.gif");
  cv::Mat f;
  ASSERT_TRUE(dec.next(f));
  const cv::Vec4b pal[4] = {kBlack, kRed, kGreen, kBlue};
  for (int y = 0; y < 8; ++y) EXPECT_EQ(f.at<cv::Vec4b>(y, 0), pal[rowColour[std::size_t(y)]]) << "row " << y;
}

TEST(Gif, DelaysOfZeroAndOneCountAsTenCentiseconds) {
  auto dir = freshTempDir();
  std::string s = gifHeader(2, 2);
  s += gifFrame(0, 0, 2, 2, {1, 1, 1, 1}, 1, 0, -1);
  s += gifFrame(0, 0, 2, 2, {2, 2, 2, 2}, 1, 1, -1);
  s += gifFrame(0, 0, 2, 2, {3, 3, 3, 3}, 1, 5, -1);
  s += ";";
  writeFile(dir / "d.gif", s);
  VideoReader r((dir / "d.gif").string());
  EXPECT_EQ(r.info().frameCount, 3);
  EXPECT_NEAR(r.info().fps, 3.0 / 0.25, 1e-9);
  EXPECT_EQ(r.info().format, "gif");
}

TEST(Gif, EncoderWritesRequestedDelays) {
  gif::GifEncoder enc(8, 8);
  const std::vector<int> delays = {5, 10, 25, 60};
  for (std::size_t i = 0; i < delays.size(); ++i)
    enc.add(cv::Mat(8, 8, CV_8UC4, cv::Scalar(double(40 * i), 0, 0, 255)), delays[i]);
  gif::GifDecoder dec(enc.finish(), "enc.gif");
  EXPECT_EQ(dec.delaysCs(), delays);
  EXPECT_NEAR(dec.fps(), 4.0 / 1.0, 1e-12);
}

TEST(Gif, DelaysForFpsKeepTheAverage) {
  auto d = gif::delaysForFps(240, 24.0);
  long long total = 0;
  for (int x : d) {
    total += x;
    EXPECT_TRUE(x == 4 || x == 5);
  }
  EXPECT_EQ(total, 1000);
  for (int x : gif::delaysForFps(10, 100.0)) EXPECT_EQ(x, 2);  // browsers' minimum
}

// ------------------------------------------------------------ bad inputs --

TEST(VideoIo, RefusesMissingEmptyAndCorruptFiles) {
  auto dir = freshTempDir();
  std::string missing = (dir / "nope.mp4").string();
  EXPECT_NE(errorOf([&] { VideoReader r(missing); }).find(missing), std::string::npos);
  std::string empty = (dir / "empty.mp4").string();
  writeFile(empty, "");
  std::string msg = errorOf([&] { VideoReader r(empty); });
  EXPECT_NE(msg.find(empty + ": "), std::string::npos) << msg;
  EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
  std::string text = (dir / "text.mp4").string();
  writeFile(text, std::string(5000, 'x'));
  msg = errorOf([&] { VideoReader r(text); });
  EXPECT_EQ(msg.rfind(text + ": ", 0), 0u) << msg;
  std::string emptyDir = (dir / "nothing").string();
  fs::create_directories(emptyDir);
  msg = errorOf([&] { VideoReader r(emptyDir); });
  EXPECT_EQ(msg.rfind(emptyDir + ": ", 0), 0u) << msg;
}

TEST(VideoIo, RefusesTruncatedGif) {
  auto dir = freshTempDir();
  std::string p = (dir / "clip.gif").string();
  writeClip(p, 64, 48);
  std::string bytes = readFile(p);
  std::string cut = (dir / "cut.gif").string();
  writeFile(cut, bytes.substr(0, bytes.size() / 2));
  std::string msg = errorOf([&] { VideoReader r(cut); });
  EXPECT_EQ(msg.rfind(cut + ": ", 0), 0u) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  writeFile(cut, bytes.substr(0, 10));
  EXPECT_EQ(errorOf([&] { VideoReader r(cut); }).rfind(cut + ": ", 0), 0u);
  // Corrupt LZW data: a code that is not yet in the table.
  std::string bad = gifHeader(2, 2) + "\x2C" + u16(0) + u16(0) + u16(2) + u16(2) + std::string("\0\x02\x01\x3F\0;", 6);
  writeFile(cut, bad);
  msg = errorOf([&] { VideoReader r(cut); });
  EXPECT_NE(msg.find("corrupt"), std::string::npos) << msg;
}

TEST(VideoIo, RefusesTruncatedMp4) {
  if (!haveFfmpeg()) GTEST_SKIP() << "ffmpeg not installed";
  auto dir = freshTempDir();
  std::string p = (dir / "clip.mp4").string();
  writeClip(p, 64, 48);
  std::string bytes = readFile(p);
  std::string cut = (dir / "cut.mp4").string();
  writeFile(cut, bytes.substr(0, bytes.size() / 3));
  std::string msg = errorOf([&] { VideoReader r(cut); });
  EXPECT_EQ(msg.rfind(cut + ": ", 0), 0u) << msg;
  writeFile(cut, bytes.substr(bytes.size() / 2));  // the head is missing
  msg = errorOf([&] { VideoReader r(cut); });
  EXPECT_EQ(msg.rfind(cut + ": ", 0), 0u) << msg;
}

TEST(VideoIo, ContainerCountingChecksWhileReading) {
  // FrameCounting::Container: no counting pass for MP4; the same count, and
  // the pass's checks (cut-off file, variable frame rate) made while reading.
  if (!haveFfmpeg()) GTEST_SKIP() << "ffmpeg not installed";
  auto dir = freshTempDir();
  std::string p = (dir / "clip.mp4").string();
  writeClip(p, 64, 48);
  {
    VideoReader r(p, videoLimitDefaults(), FrameCounting::Container);
    EXPECT_EQ(r.info().frameCount, kFrames);
    cv::Mat f;
    int n = 0;
    while (r.read(f)) ++n;
    EXPECT_EQ(n, kFrames);
    EXPECT_EQ(r.info().warning, "");
    r.rewind();
    EXPECT_TRUE(r.read(f));
  }
  // Sample table at the front, most of the data cut off: refused while reading,
  // with the counting pass's message.
  const std::string fast = (dir / "front.mp4").string();
  const std::string make40 = "'" + findProgram("ffmpeg") +
                             "' -v error -f lavfi -i testsrc=s=96x96:r=10 -frames:v 40 -c:v libx264 -g 5 "
                             "-pix_fmt yuv420p -movflags +faststart -y '" + fast + "'";
  ASSERT_EQ(std::system(make40.c_str()), 0);
  std::string bytes = readFile(fast);
  const std::string cut = (dir / "cut.mp4").string();
  writeFile(cut, bytes.substr(0, bytes.size() / 3));
  std::string exact = errorOf([&] { VideoReader r(cut); });
  std::string late = errorOf([&] {
    VideoReader r(cut, videoLimitDefaults(), FrameCounting::Container);
    cv::Mat f;
    while (r.read(f)) {
    }
  });
  EXPECT_NE(exact.find("truncated or corrupt video"), std::string::npos) << exact;
  EXPECT_EQ(late, exact);
  // Variable frame rate: said once a whole pass was read.
  const std::string vfr = (dir / "vfr.mp4").string();
  const std::string make = "'" + findProgram("ffmpeg") +
                           "' -v error -f lavfi -i testsrc=s=96x96:r=10 -frames:v 8 "
                           "-vf \"setpts='if(lt(N,4),N*0.1,0.4+(N-4)*0.4)/TB'\" -fps_mode passthrough -c:v libx264 "
                           "-pix_fmt yuv420p -y '" + vfr + "'";
  ASSERT_EQ(std::system(make.c_str()), 0);
  VideoReader exactVfr(vfr);
  VideoReader r(vfr, videoLimitDefaults(), FrameCounting::Container);
  EXPECT_EQ(r.info().frameCount, 8);
  EXPECT_EQ(r.info().warning, "");
  cv::Mat f;
  while (r.read(f)) {
  }
  EXPECT_EQ(r.info().warning, exactVfr.info().warning);
  EXPECT_NE(r.info().warning.find("variable frame rate"), std::string::npos);
}

TEST(VideoIo, LimitsAreChecked) {
  auto dir = freshTempDir();
  std::string p = (dir / "clip.gif").string();
  writeClip(p, 64, 48);
  VideoLimits small;
  small.maxSide = 32;
  EXPECT_NE(errorOf([&] { VideoReader r(p, small); }).find("limit"), std::string::npos);
  VideoLimits few;
  few.maxFrames = 10;
  EXPECT_NE(errorOf([&] { VideoReader r(p, few); }).find("limit"), std::string::npos);
}

// ------------------------------------------------------ temporary names --

TEST(VideoIo, NothingUnderTheFinalNameBeforeClose) {
  auto dir = freshTempDir();
  for (std::string name : {"out.gif", "out.mp4", "out.webm", "outframes"}) {
    if (name != "out.gif" && name != "outframes" && !haveFfmpeg()) continue;
    std::string p = (dir / name).string();
    {
      VideoWriter w(p, 32, 24);
      for (int i = 0; i < 3; ++i) w.write(syntheticFrame(i, 32, 24));
      EXPECT_FALSE(fs::exists(p)) << name;
      // Only the hidden temporary (ffmpeg may not have created it yet).
      auto names = listDir(dir);
      EXPECT_LE(names.size(), 1u) << name;
      for (const auto& n : names) EXPECT_EQ(n[0], '.') << name;
    }
    EXPECT_TRUE(listDir(dir).empty()) << name << ": unclosed writer left files";
  }
}

TEST(VideoIo, NothingLeftAfterAnException) {
  auto dir = freshTempDir();
  std::string p = (dir / "out.gif").string();
  EXPECT_THROW(
      {
        VideoWriter w(p, 32, 24);
        w.write(syntheticFrame(0, 32, 24));
        w.write(cv::Mat(10, 10, CV_8UC4));  // wrong size
      },
      InputError);
  EXPECT_TRUE(listDir(dir).empty());
  // And the final name appears only after close().
  VideoWriter w(p, 32, 24);
  w.write(syntheticFrame(0, 32, 24));
  EXPECT_FALSE(fs::exists(p));
  w.close();
  EXPECT_TRUE(fs::exists(p));
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"out.gif"});
}

TEST(VideoIo, WriterRefusesBadPaths) {
  auto dir = freshTempDir();
  std::string msg = errorOf([&] { VideoWriter w((dir / "no" / "such" / "x.gif").string(), 8, 8); });
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  EXPECT_NE(errorOf([] { videoFormatFromPath("a.avi"); }).find("unsupported"), std::string::npos);
  EXPECT_EQ(videoFormatFromPath("a.MP4"), VideoFormat::Mp4);
  EXPECT_EQ(videoFormatFromPath("a.gif"), VideoFormat::Gif);
  EXPECT_EQ(videoFormatFromPath("a.webm"), VideoFormat::WebM);
  EXPECT_EQ(videoFormatFromPath("out/frames"), VideoFormat::PngSequence);
  EXPECT_EQ(videoFormatFromPath(dir.string() + "/"), VideoFormat::PngSequence);
}

TEST(VideoIo, MissingFfmpegSaysToRunSetup) {
  const char* old = std::getenv("PATH");
  std::string saved = old ? old : "";
  auto dir = freshTempDir();
  setenv("PATH", dir.string().c_str(), 1);
  std::string msg = errorOf([&] { VideoWriter w((dir / "x.mp4").string(), 8, 8); });
  setenv("PATH", saved.c_str(), 1);
  EXPECT_NE(msg.find("scripts/setup.sh"), std::string::npos) << msg;
  EXPECT_TRUE(listDir(dir).empty());
}

// --------------------------------------------------------- frame folders --

TEST(VideoIo, ReadsAFolderOfNumberedFramesInNumericOrder) {
  auto dir = freshTempDir();
  const std::vector<std::pair<std::string, int>> files = {
      {"img10.png", 2}, {"img2.png", 1}, {"img1.jpg", 0}, {"img11.png", 3}};
  for (auto& [name, k] : files) {
    cv::Mat f(20, 30, CV_8UC3, cv::Scalar(60.0 * k, 100, 200));
    ASSERT_TRUE(cv::imwrite((dir / name).string(), f));
  }
  writeFile(dir / "notes.txt", "not a frame");
  VideoReader r(dir.string());
  EXPECT_EQ(r.info().format, "frames");
  EXPECT_EQ(r.info().frameCount, 4);
  EXPECT_EQ(r.info().width, 30);
  EXPECT_EQ(r.info().height, 20);
  EXPECT_GT(r.info().fps, 0);
  cv::Mat bgr;
  for (int k = 0; k < 4; ++k) {
    ASSERT_TRUE(r.read(bgr));
    EXPECT_NEAR(cv::mean(bgr)[0], 60.0 * k, 3.0) << "frame " << k;
  }
  EXPECT_FALSE(r.read(bgr));
  // A frame of another size is refused, naming that frame.
  cv::imwrite((dir / "img12.png").string(), cv::Mat(5, 5, CV_8UC3, cv::Scalar(0, 0, 0)));
  VideoReader r2(dir.string());
  std::string msg = errorOf([&] {
    while (r2.read(bgr)) {
    }
  });
  EXPECT_NE(msg.find("img12.png"), std::string::npos) << msg;
}

TEST(VideoIo, ReadFirstFrameOfVideoAndImage) {
  auto dir = freshTempDir();
  std::string p = (dir / "clip.gif").string();
  writeClip(p, 64, 48);
  cv::Mat f = readFirstFrame(p);
  ASSERT_EQ(f.type(), CV_8UC3);
  EXPECT_LE(maxDiff(opaqueMean(f, 64, 48), frameColour(0)), 0.5);
  std::string img = (dir / "still.png").string();
  cv::imwrite(img, cv::Mat(10, 12, CV_8UC3, cv::Scalar(1, 2, 3)));
  f = readFirstFrame(img);
  EXPECT_EQ(f.size(), cv::Size(12, 10));
  EXPECT_EQ(f.at<cv::Vec3b>(5, 5), cv::Vec3b(1, 2, 3));
}

}  // namespace
}  // namespace sketchanim
