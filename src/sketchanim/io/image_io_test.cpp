// Image input/output: formats, alpha, bit depths, header checks before
// decoding, broken files, masks, atomic and deterministic PNG writing.
#include "sketchanim/io/image_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sketchanim/core/error.h"
#include "test_util.h"

namespace sketchanim {
namespace {
namespace fs = std::filesystem;
using testing::freshTempDir;
using testing::listDir;
using testing::readFile;
using testing::writeFile;

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

/// A 40x30 BGRA test picture: colour gradient, alpha 0 in the top-left
/// 10x10 corner, alpha 128 in the next band.
cv::Mat testPicture() {
  cv::Mat m(30, 40, CV_8UC4);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      uchar a = (x < 10 && y < 10) ? 0 : (x < 20 && y < 10) ? 128 : 255;
      m.at<cv::Vec4b>(y, x) = cv::Vec4b(uchar(6 * x), uchar(8 * y), 77, a);
    }
  return m;
}

std::string u32be(std::uint32_t v) {
  return std::string{char(v >> 24), char((v >> 16) & 0xFF), char((v >> 8) & 0xFF), char(v & 0xFF)};
}

std::string chunk(const std::string& type, const std::string& data) {
  return u32be(std::uint32_t(data.size())) + type + data + u32be(0);  // CRC not checked before the size
}

TEST(ImageIo, PngWithAlphaRoundTripsExactly) {
  auto dir = freshTempDir();
  std::string p = (dir / "a.png").string();
  cv::Mat pic = testPicture();
  writePng(p, pic);
  LoadedImage img = loadImage(p);
  ASSERT_EQ(img.bgra.type(), CV_8UC4);
  EXPECT_TRUE(img.hasAlpha);
  EXPECT_EQ(cv::norm(img.bgra, pic, cv::NORM_INF), 0.0);
  ImageHeader h = readImageHeader(p);
  EXPECT_EQ(h.format, "png");
  EXPECT_EQ(h.width, 40);
  EXPECT_EQ(h.height, 30);
}

TEST(ImageIo, OtherFormats) {
  auto dir = freshTempDir();
  cv::Mat bgr;
  cv::cvtColor(testPicture(), bgr, cv::COLOR_BGRA2BGR);
  for (std::string ext : {"jpg", "bmp", "webp"}) {
    std::string p = (dir / ("a." + ext)).string();
    if (ext == "webp" && !cv::haveImageWriter(p)) continue;
    ASSERT_TRUE(cv::imwrite(p, bgr, {cv::IMWRITE_JPEG_QUALITY, 95, cv::IMWRITE_WEBP_QUALITY, 101})) << ext;
    ImageHeader h = readImageHeader(p);
    EXPECT_EQ(h.width, 40) << ext;
    EXPECT_EQ(h.height, 30) << ext;
    LoadedImage img = loadImage(p);
    ASSERT_EQ(img.bgra.type(), CV_8UC4) << ext;
    EXPECT_FALSE(img.hasAlpha) << ext;
    cv::Mat back;
    cv::cvtColor(img.bgra, back, cv::COLOR_BGRA2BGR);
    EXPECT_GT(cv::PSNR(back, bgr), ext == "jpg" ? 30.0 : 60.0) << ext;
  }
  // WebP with alpha (lossless).
  std::string p = (dir / "alpha.webp").string();
  if (cv::haveImageWriter(p) && cv::imwrite(p, testPicture(), {cv::IMWRITE_WEBP_QUALITY, 101})) {
    LoadedImage img = loadImage(p);
    EXPECT_TRUE(img.hasAlpha);
    EXPECT_EQ(img.bgra.at<cv::Vec4b>(2, 2)[3], 0);
  }
}

TEST(ImageIo, SixteenBitAndGreyBecomeEightBitBgra) {
  auto dir = freshTempDir();
  std::string p16 = (dir / "deep.png").string();
  cv::Mat deep(4, 5, CV_16UC3, cv::Scalar(65535, 32896, 257));
  ASSERT_TRUE(cv::imwrite(p16, deep));
  LoadedImage img = loadImage(p16);
  ASSERT_EQ(img.bgra.type(), CV_8UC4);
  EXPECT_EQ(img.bgra.at<cv::Vec4b>(1, 1), cv::Vec4b(255, 128, 1, 255));

  std::string pg = (dir / "grey.png").string();
  ASSERT_TRUE(cv::imwrite(pg, cv::Mat(4, 5, CV_8UC1, cv::Scalar(99))));
  img = loadImage(pg);
  ASSERT_EQ(img.bgra.type(), CV_8UC4);
  EXPECT_EQ(img.bgra.at<cv::Vec4b>(2, 3), cv::Vec4b(99, 99, 99, 255));
  EXPECT_FALSE(img.hasAlpha);

  std::string pg16 = (dir / "grey16.png").string();
  ASSERT_TRUE(cv::imwrite(pg16, cv::Mat(4, 5, CV_16UC1, cv::Scalar(257 * 200))));
  img = loadImage(pg16);
  EXPECT_EQ(img.bgra.at<cv::Vec4b>(0, 0), cv::Vec4b(200, 200, 200, 255));
}

TEST(ImageIo, HugeHeaderIsRefusedBeforeDecoding) {
  auto dir = freshTempDir();
  std::string p = (dir / "huge.png").string();
  std::string ihdr = u32be(30000) + u32be(30000) + std::string("\x08\x06\x00\x00\x00", 5);
  writeFile(p, std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", "xx") + chunk("IEND", ""));
  std::string msg = errorOf([&] { loadImage(p); });
  EXPECT_EQ(msg.rfind(p + ": ", 0), 0u) << msg;
  EXPECT_NE(msg.find("30000x30000"), std::string::npos) << msg;
  EXPECT_NE(msg.find("16384"), std::string::npos) << msg;  // names the limit
  ImageLimits tight;
  tight.maxSide = 100000;
  tight.maxPixels = 1000;
  msg = errorOf([&] { loadImage(p, tight); });
  EXPECT_NE(msg.find("1000 pixels"), std::string::npos) << msg;
}

TEST(ImageIo, BrokenFilesGiveClearErrors) {
  auto dir = freshTempDir();
  auto expectError = [&](const std::string& name, const std::string& bytes, const std::string& word) {
    std::string p = (dir / name).string();
    writeFile(p, bytes);
    std::string msg = errorOf([&] { loadImage(p); });
    EXPECT_EQ(msg.rfind(p + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find(word), std::string::npos) << msg;
  };
  expectError("empty.png", "", "empty");
  expectError("text.png", "hello, I am not a picture\n", "not a PNG");
  std::string png;
  {
    std::vector<uchar> buf;
    cv::imencode(".png", testPicture(), buf);
    png.assign(buf.begin(), buf.end());
  }
  expectError("cut.png", png.substr(0, png.size() / 2), "truncated");
  expectError("cut2.png", png.substr(0, 20), "truncated");
  std::string jpg;
  {
    std::vector<uchar> buf;
    cv::Mat bgr;
    cv::cvtColor(testPicture(), bgr, cv::COLOR_BGRA2BGR);
    cv::imencode(".jpg", bgr, buf);
    jpg.assign(buf.begin(), buf.end());
  }
  expectError("cut.jpg", jpg.substr(0, jpg.size() * 2 / 3), "truncated");
  std::string bmp;
  {
    std::vector<uchar> buf;
    cv::imencode(".bmp", cv::Mat(30, 40, CV_8UC3, cv::Scalar(1, 2, 3)), buf);
    bmp.assign(buf.begin(), buf.end());
  }
  expectError("cut.bmp", bmp.substr(0, bmp.size() / 2), "truncated");
  std::string missing = (dir / "missing.png").string();
  EXPECT_EQ(errorOf([&] { loadImage(missing); }).rfind(missing + ": ", 0), 0u);
  EXPECT_EQ(errorOf([&] { loadImage(dir.string()); }).rfind(dir.string() + ": ", 0), 0u);
  // A PNG whose IDAT is garbage: structure fine, decoding fails.
  std::string ihdr = u32be(4) + u32be(4) + std::string("\x08\x02\x00\x00\x00", 5);
  expectError("garbage.png",
              std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", "garbage") + chunk("IEND", ""),
              "decode");
}

TEST(ImageIo, OnePixelImageIsAccepted) {
  auto dir = freshTempDir();
  std::string p = (dir / "one.png").string();
  writePng(p, cv::Mat(1, 1, CV_8UC3, cv::Scalar(5, 6, 7)));
  LoadedImage img = loadImage(p);
  EXPECT_EQ(img.bgra.size(), cv::Size(1, 1));
  EXPECT_EQ(img.bgra.at<cv::Vec4b>(0, 0), cv::Vec4b(5, 6, 7, 255));
}

TEST(ImageIo, MasksFromGreyAndFromAlpha) {
  auto dir = freshTempDir();
  cv::Mat grey(10, 12, CV_8UC1, cv::Scalar(0));
  grey(cv::Rect(2, 3, 4, 5)).setTo(200);
  std::string p = (dir / "mask.png").string();
  writePng(p, grey);
  cv::Mat m = loadMask(p, 12, 10);
  ASSERT_EQ(m.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(m), 20);
  EXPECT_EQ(m.at<uchar>(4, 3), 255);
  EXPECT_EQ(m.at<uchar>(0, 0), 0);
  std::string msg = errorOf([&] { loadMask(p, 13, 10); });
  EXPECT_NE(msg.find("12x10"), std::string::npos) << msg;
  // White on transparent.
  cv::Mat rgba(10, 12, CV_8UC4, cv::Scalar(255, 255, 255, 0));
  rgba(cv::Rect(0, 0, 3, 3)).setTo(cv::Scalar(255, 255, 255, 255));
  writePng(p, rgba);
  EXPECT_EQ(cv::countNonZero(loadMask(p)), 9);
}

TEST(ImageIo, WritePngIsAtomicAndDeterministic) {
  auto dir = freshTempDir();
  std::string a = (dir / "a.png").string(), b = (dir / "b.png").string();
  writePng(a, testPicture());
  writePng(b, testPicture());
  EXPECT_EQ(readFile(a), readFile(b));
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"a.png", "b.png"}));
  EXPECT_THROW(writePng((dir / "no" / "c.png").string(), testPicture()), InputError);
  EXPECT_THROW(writePng(a, cv::Mat(3, 3, CV_32FC1)), InputError);
  EXPECT_EQ(listDir(dir).size(), 2u);
}

TEST(ImageIo, GifIsPointedToTheVideoReader) {
  auto dir = freshTempDir();
  std::string p = (dir / "x.png").string();
  writeFile(p, std::string("GIF89a\x01\x00\x01\x00\x00\x00\x00;", 14));
  EXPECT_NE(errorOf([&] { loadImage(p); }).find("GIF"), std::string::npos);
}

}  // namespace
}  // namespace sketchanim

// Found by fuzz_image: a 135-byte "WebP" with "DICM" at byte 128 made OpenCV
// hand it to GDCM, which failed an assertion and aborted the process (and
// the studio loads uploads in-process). It is refused with a clear error now.
TEST(ImageIo, WebpHeaderWithDicomSignatureIsRefusedNotAborted) {
  std::string bytes = std::string("RIFF\x14\x00\x00\x00WEBPVP8X", 16) + std::string("WE", 2);
  bytes.resize(128, '\0');
  bytes += std::string("DICM\x9b\x7b\x40", 7);
  try {
    sketchanim::loadImageFromMemory(bytes, "x.webp");
    FAIL() << "accepted";
  } catch (const sketchanim::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.webp"), std::string::npos) << e.what();
  }
}
