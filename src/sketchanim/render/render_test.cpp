// Rasterizer: texture reproduction, watertight coverage, z-order, output.
#include "sketchanim/render/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sketchanim/rig/lbs.h"

using namespace sketchanim;

namespace {

// A grid mesh on [x0, x1] x [y0, y1] with nx by ny cells; interior vertices
// jittered by up to `jitter` of a cell so edges run at odd angles.
void gridMesh(double x0, double y0, double x1, double y1, int nx, int ny, double jitter, unsigned seed,
              Eigen::MatrixX2d& V, Eigen::MatrixX3i& F) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  V.resize((nx + 1) * (ny + 1), 2);
  const double cx = (x1 - x0) / nx, cy = (y1 - y0) / ny;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const bool inner = i > 0 && i < nx && j > 0 && j < ny;
      V.row(j * (nx + 1) + i) << x0 + cx * (i + (inner ? u(rng) : 0)), y0 + cy * (j + (inner ? u(rng) : 0));
    }
  F.resize(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      // Positive shoelace area in (x, y-down) numbers: a, b, d then a, d, c.
      F.row(f++) << a, b, d;
      F.row(f++) << a, d, c;
    }
}

cv::Mat randomTexture(int w, int h, bool alpha, unsigned seed) {
  cv::Mat t(h, w, CV_8UC4);
  cv::RNG rng(seed);
  rng.fill(t, cv::RNG::UNIFORM, 0, 256);
  if (!alpha)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) t.at<cv::Vec4b>(y, x)[3] = 255;
  return t;
}

int maxAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  double m = 0;
  cv::minMaxLoc(d.reshape(1), nullptr, &m);
  return static_cast<int>(m);
}

}  // namespace

TEST(Render, IdentityReproducesTexture) {
  for (bool alpha : {false, true}) {
    const cv::Mat tex = randomTexture(40, 28, alpha, 11);
    Eigen::MatrixX2d V;
    Eigen::MatrixX3i F;
    gridMesh(0, 0, 40, 28, 1, 1, 0, 1, V, F);  // the unit square scaled to the texture
    for (int samples : {1, 2, 3}) {
      RenderOptions opt;
      opt.width = 40;
      opt.height = 28;
      opt.samples = samples;
      const cv::Mat img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
      ASSERT_EQ(img.type(), CV_8UC4);
      if (!alpha) {
        EXPECT_LE(maxAbsDiff(img, tex), 1) << "samples " << samples;
      } else {
        // Straight colour is only defined up to premultiplication rounding: compare premultiplied.
        for (int y = 0; y < 28; ++y)
          for (int x = 0; x < 40; ++x) {
            const cv::Vec4b p = img.at<cv::Vec4b>(y, x), q = tex.at<cv::Vec4b>(y, x);
            ASSERT_LE(std::abs(p[3] - q[3]), 1);
            for (int c = 0; c < 3; ++c) ASSERT_LE(std::abs(p[c] * p[3] - q[c] * q[3]) / 255.0, 1.5);
          }
      }
    }
  }
}

TEST(Render, ScaledViewSamplesTextureBilinearly) {
  // Texture 2x1: black | white; rendered at 4x, the middle pixels blend.
  cv::Mat tex(1, 2, CV_8UC4, cv::Scalar(0, 0, 0, 255));
  tex.at<cv::Vec4b>(0, 1) = cv::Vec4b(255, 255, 255, 255);
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 0, 2, 1, 1, 1, 0, 1, V, F);
  RenderOptions opt;
  opt.width = 8;
  opt.height = 4;
  opt.view << 4, 0, 0, 0, 4, 0;
  const cv::Mat img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  // Pixel x has centre u = (x + 0.5) / 4; bilinear weight of the white texel = clamp(u - 0.5, 0, 1).
  for (int x = 0; x < 8; ++x) {
    const double u = (x + 0.5) / 4.0;
    const double want = 255 * std::clamp(u - 0.5, 0.0, 1.0);
    EXPECT_NEAR(img.at<cv::Vec4b>(2, x)[0], want, 1.0) << x;
  }
}

TEST(Render, GridCoversEverySampleExactlyOnce) {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(3.3, 2.7, 57.9, 41.2, 13, 9, 0.35, 5, V, F);
  for (int samples : {1, 2}) {
    RenderOptions opt;
    opt.width = 64;
    opt.height = 48;
    opt.samples = samples;
    const cv::Mat count = coverageCount(V, F, opt);
    ASSERT_EQ(count.rows, 48 * samples);
    int inside = 0;
    for (int j = 0; j < count.rows; ++j)
      for (int i = 0; i < count.cols; ++i) {
        const double x = (i + 0.5) / samples, y = (j + 0.5) / samples;
        const bool in = x > 3.3 && x < 57.9 && y > 2.7 && y < 41.2;
        const int c = count.at<int32_t>(j, i);
        if (in) {
          ++inside;
          ASSERT_EQ(c, 1) << "sample " << i << "," << j;
        } else {
          ASSERT_EQ(c, 0) << "sample " << i << "," << j;
        }
      }
    EXPECT_GT(inside, 0);
  }
  // Constant colour: every pixel fully inside is opaque with that exact colour.
  cv::Mat tex(48, 64, CV_8UC4, cv::Scalar(30, 140, 220, 255));
  RenderOptions opt;
  opt.width = 64;
  opt.height = 48;
  const cv::Mat img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  for (int y = 3; y < 41; ++y)
    for (int x = 4; x < 57; ++x) ASSERT_EQ(img.at<cv::Vec4b>(y, x), cv::Vec4b(30, 140, 220, 255)) << x << "," << y;
}

TEST(Render, SharedVertexFanAndEdgesThroughSampleCentres) {
  // A fan around a vertex sitting exactly on a sample centre, with edges
  // passing exactly through sample centres (axis-aligned and diagonal).
  Eigen::MatrixX2d V(9, 2);
  V << 8.5, 8.5, 2.5, 2.5, 8.5, 2.5, 14.5, 2.5, 14.5, 8.5, 14.5, 14.5, 8.5, 14.5, 2.5, 14.5, 2.5, 8.5;
  Eigen::MatrixX3i F(8, 3);
  for (int k = 0; k < 8; ++k) F.row(k) << 0, 1 + k, 1 + (k + 1) % 8;
  // Orientation is handled either way; count must be exactly one inside.
  RenderOptions opt;
  opt.width = 17;
  opt.height = 17;
  opt.samples = 1;
  const cv::Mat count = coverageCount(V, F, opt);
  for (int j = 0; j < 17; ++j)
    for (int i = 0; i < 17; ++i) {
      const double x = i + 0.5, y = j + 0.5;
      const bool strictlyIn = x > 2.5 && x < 14.5 && y > 2.5 && y < 14.5;
      if (strictlyIn) {
        ASSERT_EQ(count.at<int32_t>(j, i), 1) << i << "," << j;
      }
      ASSERT_LE(count.at<int32_t>(j, i), 1) << i << "," << j;
    }
}

TEST(Render, LargerZWins) {
  // Texture: left half red, right half blue. Two overlapping triangles look
  // up the two halves; the one with the larger z must show in the overlap.
  cv::Mat tex(10, 20, CV_8UC4, cv::Scalar(0, 0, 255, 255));
  tex(cv::Rect(10, 0, 10, 10)).setTo(cv::Scalar(255, 0, 0, 255));
  Eigen::MatrixX2d V(6, 2), UV(6, 2);
  V << 2, 2, 30, 2, 2, 30, 4, 4, 30, 30, 4, 30;
  UV << 2, 2, 8, 2, 2, 8, 12, 2, 18, 8, 12, 8;
  // Orient both positively: triangle 0: (2,2),(30,2),(2,30) has positive area.
  Eigen::MatrixX3i F(2, 3);
  F << 0, 1, 2, 3, 4, 5;
  RenderOptions opt;
  opt.width = 32;
  opt.height = 32;
  for (bool swapOrder : {false, true}) {
    Eigen::MatrixX3i G = F;
    if (swapOrder) G << 3, 4, 5, 0, 1, 2;
    Eigen::VectorXd z(6);
    z << 1, 1, 1, 2, 2, 2;
    cv::Mat img = renderMesh(V, G, UV, z, tex, opt);
    EXPECT_EQ(img.at<cv::Vec4b>(18, 10), cv::Vec4b(255, 0, 0, 255));  // blue (second) in front
    z << 3, 3, 3, 2, 2, 2;
    img = renderMesh(V, G, UV, z, tex, opt);
    EXPECT_EQ(img.at<cv::Vec4b>(18, 10), cv::Vec4b(0, 0, 255, 255));  // red in front
    opt.depth = DepthInterpolation::PerTriangle;
    img = renderMesh(V, G, UV, z, tex, opt);
    EXPECT_EQ(img.at<cv::Vec4b>(18, 10), cv::Vec4b(0, 0, 255, 255));
    opt.depth = DepthInterpolation::PerPixel;
  }
}

TEST(Render, SizeTransparencyAndBackground) {
  cv::Mat tex(20, 20, CV_8UC4, cv::Scalar(10, 20, 30, 255));
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(5, 5, 15, 15, 2, 2, 0, 1, V, F);
  RenderOptions opt;
  opt.width = 37;
  opt.height = 23;
  cv::Mat img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  EXPECT_EQ(img.cols, 37);
  EXPECT_EQ(img.rows, 23);
  EXPECT_EQ(img.at<cv::Vec4b>(1, 30), cv::Vec4b(0, 0, 0, 0));
  EXPECT_EQ(img.at<cv::Vec4b>(10, 10), cv::Vec4b(10, 20, 30, 255));
  // A silhouette pixel half covered: alpha about half.
  Eigen::MatrixX2d V2 = V;
  V2.col(0).array() += 0.5;
  img = renderMesh(V2, F, V, Eigen::VectorXd(), tex, opt);
  EXPECT_NEAR(img.at<cv::Vec4b>(10, 5)[3], 128, 1);
  opt.transparent = false;
  opt.backgroundColor = cv::Scalar(200, 100, 0, 255);
  img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  EXPECT_EQ(img.at<cv::Vec4b>(1, 30), cv::Vec4b(200, 100, 0, 255));
  EXPECT_EQ(img.at<cv::Vec4b>(10, 10), cv::Vec4b(10, 20, 30, 255));
  opt.backgroundImage = cv::Mat(23, 37, CV_8UC3, cv::Scalar(1, 2, 3));
  img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  EXPECT_EQ(img.at<cv::Vec4b>(1, 30), cv::Vec4b(1, 2, 3, 255));
  opt.backgroundImage = cv::Mat(5, 5, CV_8UC3);
  EXPECT_THROW(renderMesh(V, F, V, Eigen::VectorXd(), tex, opt), std::invalid_argument);
}

TEST(Render, TwoThreadsEqualOneAndFoldsAreDrawn) {
  const cv::Mat tex = randomTexture(64, 64, true, 3);
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 0, 64, 64, 12, 12, 0.3, 9, V, F);
  Eigen::MatrixX2d D = V;
  for (int v = 0; v < D.rows(); ++v) D.row(v) << 70 - 0.9 * V(v, 0) + 0.2 * V(v, 1), 5 + 0.8 * V(v, 1);  // mirrored
  Eigen::VectorXd z = V.col(0) / 10.0;
  RenderOptions opt;
  opt.width = 80;
  opt.height = 75;
  const cv::Mat a = renderMesh(D, F, V, z, tex, opt);
  opt.threads = 2;
  const cv::Mat b = renderMesh(D, F, V, z, tex, opt);
  EXPECT_EQ(maxAbsDiff(a, b), 0);
  EXPECT_GT(a.at<cv::Vec4b>(40, 35)[3], 0);  // mirrored (negative area) triangles are drawn
}

TEST(Render, BadInputThrows) {
  const cv::Mat tex(4, 4, CV_8UC4, cv::Scalar::all(255));
  Eigen::MatrixX2d V(3, 2);
  V << 0, 0, 1, 0, 0, 1;
  Eigen::MatrixX3i F(1, 3);
  F << 0, 1, 3;
  EXPECT_THROW(renderMesh(V, F, V, Eigen::VectorXd(), tex), std::invalid_argument);
  F << 0, 1, 2;
  EXPECT_THROW(renderMesh(V, F, V, Eigen::VectorXd(2), tex), std::invalid_argument);
  EXPECT_THROW(renderMesh(V, F, V, Eigen::VectorXd(), cv::Mat()), std::invalid_argument);
}

TEST(Render, TransparentTexelsHideNothingAndSoftEdgesBlendOverTheBody) {
  // Texture: left half opaque red, right quarter transparent, last quarter half-transparent green.
  cv::Mat tex(10, 40, CV_8UC4, cv::Scalar(0, 0, 255, 255));
  tex(cv::Rect(20, 0, 10, 10)).setTo(cv::Scalar(0, 0, 0, 0));
  tex(cv::Rect(30, 0, 10, 10)).setTo(cv::Scalar(0, 255, 0, 128));
  Eigen::MatrixX2d V(6, 2), UV(6, 2);
  V << 0, 0, 20, 0, 0, 20, 0, 0, 20, 0, 0, 20;  // two copies of the same triangle
  UV << 2, 2, 8, 2, 2, 8, 22, 2, 28, 2, 22, 8;
  Eigen::MatrixX3i F(2, 3);
  F << 0, 1, 2, 3, 4, 5;
  Eigen::VectorXd z(6);
  z << 0, 0, 0, 1, 1, 1;  // the second (transparent-textured) copy is in front
  RenderOptions opt;
  opt.width = 20;
  opt.height = 20;
  cv::Mat img = renderMesh(V, F, UV, z, tex, opt);
  EXPECT_EQ(img.at<cv::Vec4b>(5, 5), cv::Vec4b(0, 0, 255, 255));  // red shows through
  UV.bottomRows(3) << 32, 2, 38, 2, 32, 8;  // front copy half-transparent green
  img = renderMesh(V, F, UV, z, tex, opt);
  const cv::Vec4b p = img.at<cv::Vec4b>(5, 5);
  EXPECT_EQ(p[3], 255);
  EXPECT_NEAR(p[1], 128, 2);  // green over red, 50/50
  EXPECT_NEAR(p[2], 127, 2);
}

TEST(Render, ReusedRendererEqualsOneOff) {
  const cv::Mat texBgra = randomTexture(64, 64, true, 8);
  const RenderTexture tex = prepareTexture(texBgra);
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(4, 4, 60, 60, 7, 7, 0.3, 2, V, F);
  MeshRenderer renderer;
  RenderOptions big, small;
  big.width = big.height = 70;
  small.width = 30;
  small.height = 20;
  small.samples = 3;
  const cv::Mat a = renderer.render(V, F, V, Eigen::VectorXd(), tex, big);
  const cv::Mat b = renderer.render(V * 0.4, F, V, Eigen::VectorXd(), tex, small);  // smaller, after a bigger one
  EXPECT_EQ(maxAbsDiff(b, renderMesh(V * 0.4, F, V, Eigen::VectorXd(), tex, small)), 0);
  EXPECT_EQ(maxAbsDiff(renderer.render(V, F, V, Eigen::VectorXd(), tex, big), a), 0);
}

TEST(Render, ReusedDepthLayersComeBackEmpty) {
  // The tile layers are cleared only where a render wrote them: a renderer
  // reused across sample counts, sizes that are not multiples of the tile or
  // of 4 pixels, a mesh running off the frame and a discarding alpha cutoff
  // must give what a fresh one gives, every time.
  const cv::Mat texBgra = randomTexture(64, 64, true, 9);
  const RenderTexture tex = prepareTexture(texBgra);
  Eigen::MatrixX2d Va;
  Eigen::MatrixX3i Fa;
  gridMesh(-6, 3, 75, 66, 9, 8, 0.3, 5, Va, Fa);
  // Two copies, the second turned and shifted, at crossing depths: both layers are used.
  Eigen::MatrixX2d V(2 * Va.rows(), 2);
  V << Va, (Va * Eigen::Rotation2Dd(0.4).toRotationMatrix().transpose()).rowwise() + Eigen::RowVector2d(12, -15);
  Eigen::MatrixX3i F(2 * Fa.rows(), 3);
  F << Fa, (Fa.array() + static_cast<int>(Va.rows())).matrix();
  Eigen::VectorXd z(V.rows());
  for (Eigen::Index v = 0; v < V.rows(); ++v) z(v) = v < Va.rows() ? V(v, 0) / 9.0 : 4.0 - V(v, 1) / 11.0;
  MeshRenderer renderer;
  int k = 0;
  for (int samples : {2, 1, 3, 1, 2, 4, 2}) {
    RenderOptions opt;
    opt.width = 70 - 3 * k;
    opt.height = 67 + 5 * k;
    opt.samples = samples;
    opt.alphaCutoff = k % 3 == 2 ? 60 : 0;
    opt.transparent = k % 2 == 0;
    const Eigen::MatrixX2d UV = (Eigen::MatrixX2d(V.rows(), 2) << Va, Va).finished();
    const cv::Mat got = renderer.render(V, F, UV, z, tex, opt);
    EXPECT_EQ(maxAbsDiff(got, renderMesh(V, F, UV, z, tex, opt)), 0) << "render " << k;
    EXPECT_GT(cv::countNonZero(got.reshape(1)), 0);
    ++k;
  }
}

TEST(Render, TransparencyBitPlaneIsOptional) {
  // Without the alpha-0 bit plane (e.g. a RenderTexture filled by hand) the
  // transparency test reads the alpha bytes: same pixels.
  cv::Mat texBgra = randomTexture(60, 50, true, 12);
  for (int y = 0; y < 50; ++y)
    for (int x = 0; x < 60; ++x)
      if ((x / 7 + y / 5) % 3 == 0) texBgra.at<cv::Vec4b>(y, x)[3] = 0;
  const RenderTexture tex = prepareTexture(texBgra);
  RenderTexture plain = tex;
  plain.transparentBits.clear();
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(2, 2, 58, 48, 8, 7, 0.3, 6, V, F);
  for (int samples : {1, 2}) {
    RenderOptions opt;
    opt.width = 64;
    opt.height = 54;
    opt.samples = samples;
    const cv::Mat a = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
    EXPECT_EQ(maxAbsDiff(a, renderMesh(V, F, V, Eigen::VectorXd(), plain, opt)), 0) << samples;
    EXPECT_GT(cv::countNonZero(a.reshape(1)), 0);
  }
}

namespace {

using T23 = Eigen::Matrix<double, 2, 3>;

T23 rotationAbout(double angle, double cx, double cy) {
  T23 t;
  t << std::cos(angle), -std::sin(angle), 0, std::sin(angle), std::cos(angle), 0;
  t.col(2) = Eigen::Vector2d(cx, cy) - t.leftCols<2>() * Eigen::Vector2d(cx, cy);
  return t;
}

// Two rectangles side by side in one mesh: the body [10, 40] x [10, 50]
// (bone 0) and an arm [44, 74] x [24, 32] (bone 1), each a jittered grid;
// texture: body blue, arm red (opaque), transparent elsewhere.
struct BodyAndArm {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  Eigen::MatrixXd W;
  cv::Mat tex;
  BodyAndArm() {
    Eigen::MatrixX2d Vb, Va;
    Eigen::MatrixX3i Fb, Fa;
    gridMesh(10, 10, 40, 50, 6, 8, 0.3, 1, Vb, Fb);
    gridMesh(44, 24, 74, 32, 6, 2, 0.3, 2, Va, Fa);
    V.resize(Vb.rows() + Va.rows(), 2);
    V << Vb, Va;
    F.resize(Fb.rows() + Fa.rows(), 3);
    F << Fb, (Fa.array() + static_cast<int>(Vb.rows())).matrix();
    W = Eigen::MatrixXd::Zero(V.rows(), 2);
    W.topRows(Vb.rows()).col(0).setOnes();
    W.bottomRows(Va.rows()).col(1).setOnes();
    tex = cv::Mat(80, 80, CV_8UC4, cv::Scalar(0, 0, 0, 0));
    tex(cv::Rect(10, 10, 30, 40)).setTo(cv::Scalar(255, 0, 0, 255));
    tex(cv::Rect(44, 24, 30, 8)).setTo(cv::Scalar(0, 0, 255, 255));
  }
};

}  // namespace

TEST(Render, HiddenArmIsDrawnBehindTheBody) {
  // The arm swings about its shoulder (44, 28) by 180 degrees so that it lies
  // across the body; with a negative depth (a joint hidden in the video) the
  // body covers it, with a positive one it covers the body.
  const BodyAndArm m;
  const LbsDeformer lbs(m.V, m.W);
  Eigen::MatrixX2d D;
  lbs.deform({rotationAbout(0, 0, 0), rotationAbout(M_PI, 44, 28)}, D);  // arm now on [14, 44] x [24, 32]
  RenderOptions opt;
  opt.width = opt.height = 80;
  Eigen::VectorXd boneDepth(2);
  for (double armDepth : {-1.0, 1.0}) {
    boneDepth << 0, armDepth;
    const Eigen::VectorXd z = lbs.blend(boneDepth);
    for (int threads : {1, 2}) {
      opt.threads = threads;
      const cv::Mat img = renderMesh(D, m.F, m.V, z, m.tex, opt);
      const cv::Vec4b blue(255, 0, 0, 255), red(0, 0, 255, 255);
      // Overlap (arm over the body): body in front when the arm is hidden.
      for (int x = 16; x < 39; x += 3)
        for (int y = 25; y < 31; y += 2)
          ASSERT_EQ(img.at<cv::Vec4b>(y, x), armDepth < 0 ? blue : red) << x << "," << y << " depth " << armDepth;
      // Body away from the arm: always body; the arm's old place: empty.
      EXPECT_EQ(img.at<cv::Vec4b>(15, 25), blue);
      EXPECT_EQ(img.at<cv::Vec4b>(45, 25), blue);
      EXPECT_EQ(img.at<cv::Vec4b>(28, 60), cv::Vec4b(0, 0, 0, 0));
    }
  }
  // Per-triangle depth gives the same order here.
  boneDepth << 0, -1;
  opt.depth = DepthInterpolation::PerTriangle;
  const cv::Mat img = renderMesh(D, m.F, m.V, lbs.blend(boneDepth), m.tex, opt);
  EXPECT_EQ(img.at<cv::Vec4b>(28, 25), cv::Vec4b(255, 0, 0, 255));
}

TEST(Render, RotatingTheWholeSkeletonRotatesTheRender) {
  // Every bone gets the same rotation about the image centre: LBS rotates
  // the mesh rigidly and the render rotates with it.
  const BodyAndArm m;
  Eigen::MatrixXd W = m.W;
  W.col(0) = 0.3 + 0.4 * (m.V.col(0).array() / 80.0);  // mixed weights: a real blend
  W.col(1) = 1.0 - W.col(0).array();
  const LbsDeformer lbs(m.V, W);
  RenderOptions opt;
  opt.width = opt.height = 84;
  opt.view << 1, 0, 2, 0, 1, 2;  // the mesh centred in the frame (centre 42, 42 in output)
  Eigen::MatrixX2d D;
  lbs.deform({rotationAbout(0, 40, 40), rotationAbout(0, 40, 40)}, D);
  const cv::Mat rest = renderMesh(D, m.F, m.V, Eigen::VectorXd(), m.tex, opt);
  // Quarter and half turns map pixel centres onto pixel centres: the image
  // rotates exactly, up to the silhouette's sample pattern (edge pixels).
  const std::pair<double, cv::RotateFlags> turns[] = {{M_PI / 2, cv::ROTATE_90_CLOCKWISE}, {M_PI, cv::ROTATE_180}};
  for (const auto& [angle, flag] : turns) {
    const T23 R = rotationAbout(angle, 40, 40);  // y down: a positive angle turns clockwise on screen
    lbs.deform({R, R}, D);
    const cv::Mat img = renderMesh(D, m.F, m.V, Eigen::VectorXd(), m.tex, opt);
    cv::Mat want;
    cv::rotate(rest, want, flag);
    int interior = 0;
    for (int y = 1; y < 83; ++y)
      for (int x = 1; x < 83; ++x) {
        bool solid = true;  // all 3x3 neighbours of the expected pixel opaque: not a silhouette pixel
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) solid &= want.at<cv::Vec4b>(y + dy, x + dx)[3] == 255;
        if (!solid) continue;
        ++interior;
        const cv::Vec4b a = img.at<cv::Vec4b>(y, x), b = want.at<cv::Vec4b>(y, x);
        for (int c = 0; c < 4; ++c) ASSERT_LE(std::abs(a[c] - b[c]), 1) << angle << " at " << x << "," << y;
      }
    EXPECT_GT(interior, 900);
    // Coverage (total alpha) is preserved up to the edge pattern.
    EXPECT_NEAR(cv::sum(img)[3], cv::sum(rest)[3], 0.01 * cv::sum(rest)[3]);
  }
  // An odd angle: the arm's far end moves to where the rotation puts it.
  const double a = 0.6;
  const T23 R = rotationAbout(a, 40, 40);
  lbs.deform({R, R}, D);
  const cv::Mat img = renderMesh(D, m.F, m.V, Eigen::VectorXd(), m.tex, opt);
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(70, 28), Eigen::Vector2d(25, 20), Eigen::Vector2d(30, 45)}) {
    const Eigen::Vector2d q = R * p.homogeneous() + Eigen::Vector2d(2, 2);  // mesh -> output
    const cv::Vec4b want = m.tex.at<cv::Vec4b>(static_cast<int>(p.y()), static_cast<int>(p.x()));
    EXPECT_EQ(img.at<cv::Vec4b>(static_cast<int>(q.y()), static_cast<int>(q.x())), want) << p.transpose();
  }
}

TEST(Render, IdentitySkinningReproducesTheRestImage) {
  // A jittered mesh over a soft-alpha texture, identity bone transforms, the
  // default 2x2 antialiasing and per-vertex depth: the rest image comes back.
  cv::Mat tex = randomTexture(60, 44, false, 21);
  cv::GaussianBlur(tex, tex, cv::Size(5, 5), 1.5);  // smooth colours, like a drawing
  for (int y = 0; y < 44; ++y)
    for (int x = 0; x < 60; ++x) tex.at<cv::Vec4b>(y, x)[3] = static_cast<uint8_t>(std::clamp(40 + 3 * x + y, 0, 255));
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 0, 60, 44, 10, 7, 0.35, 4, V, F);
  Eigen::MatrixXd W(V.rows(), 3);
  for (int v = 0; v < V.rows(); ++v) {
    W.row(v) << 1 + V(v, 0), 1 + V(v, 1), 30;
    W.row(v) /= W.row(v).sum();
  }
  const LbsDeformer lbs(V, W);
  Eigen::MatrixX2d D;
  lbs.deform(std::vector<T23>(3, rotationAbout(0, 0, 0)), D);
  RenderOptions opt;
  opt.width = 60;
  opt.height = 44;
  const cv::Mat img = renderMesh(D, F, V, lbs.blend(Eigen::Vector3d(1, -2, 0.5)), tex, opt);
  for (int y = 0; y < 44; ++y)
    for (int x = 0; x < 60; ++x) {
      const cv::Vec4b p = img.at<cv::Vec4b>(y, x), q = tex.at<cv::Vec4b>(y, x);
      ASSERT_LE(std::abs(p[3] - q[3]), 1) << x << "," << y;
      for (int c = 0; c < 3; ++c) ASSERT_LE(std::abs(p[c] * p[3] - q[c] * q[3]) / 255.0, 1.5) << x << "," << y;
    }
}

TEST(Render, CachedTextureClassesFollowTextureAndMesh) {
  // The renderer caches which triangles are opaque per texture and mesh;
  // a new texture or new texture coordinates must not reuse stale classes.
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(2, 2, 38, 30, 6, 5, 0.3, 3, V, F);
  cv::Mat a(32, 40, CV_8UC4, cv::Scalar(10, 200, 30, 255)), b = a.clone();
  b(cv::Rect(0, 0, 20, 32)).setTo(cv::Scalar(0, 0, 0, 0));  // left half transparent
  const RenderTexture ta = prepareTexture(a), tb = prepareTexture(b);
  EXPECT_NE(ta.id, tb.id);
  RenderOptions opt;
  opt.width = 40;
  opt.height = 32;
  MeshRenderer r;
  EXPECT_EQ(maxAbsDiff(r.render(V, F, V, Eigen::VectorXd(), ta, opt), renderMesh(V, F, V, Eigen::VectorXd(), ta, opt)), 0);
  const cv::Mat withB = r.render(V, F, V, Eigen::VectorXd(), tb, opt);
  EXPECT_EQ(maxAbsDiff(withB, renderMesh(V, F, V, Eigen::VectorXd(), tb, opt)), 0);
  EXPECT_EQ(withB.at<cv::Vec4b>(15, 10), cv::Vec4b(0, 0, 0, 0));
  Eigen::MatrixX2d UV = V;
  UV.col(0) = 40.0 - UV.col(0).array();  // mirrored lookup: now the right half is transparent
  const cv::Mat mirrored = r.render(V, F, UV, Eigen::VectorXd(), tb, opt);
  EXPECT_EQ(maxAbsDiff(mirrored, renderMesh(V, F, UV, Eigen::VectorXd(), tb, opt)), 0);
  EXPECT_EQ(mirrored.at<cv::Vec4b>(15, 30), cv::Vec4b(0, 0, 0, 0));
  EXPECT_EQ(mirrored.at<cv::Vec4b>(15, 10), cv::Vec4b(10, 200, 30, 255));
}

TEST(Render, AlphaCutoffAboveZeroTestsEverySample) {
  cv::Mat tex(20, 40, CV_8UC4, cv::Scalar(0, 0, 255, 255));
  tex(cv::Rect(20, 0, 20, 20)).setTo(cv::Scalar(0, 255, 0, 60));  // right half faint
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 0, 40, 20, 4, 2, 0.2, 6, V, F);
  RenderOptions opt;
  opt.width = 40;
  opt.height = 20;
  cv::Mat img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  EXPECT_EQ(img.at<cv::Vec4b>(10, 30)[3], 60);
  opt.alphaCutoff = 100;  // faint texels are discarded
  img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  EXPECT_EQ(img.at<cv::Vec4b>(10, 30), cv::Vec4b(0, 0, 0, 0));
  EXPECT_EQ(img.at<cv::Vec4b>(10, 10), cv::Vec4b(0, 0, 255, 255));
  opt.alphaCutoff = 255;  // everything discarded
  img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  EXPECT_EQ(cv::countNonZero(img.reshape(1)), 0);
  opt.alphaCutoff = -1;  // nothing discarded, also fully transparent texels
  tex(cv::Rect(0, 0, 20, 20)).setTo(cv::Scalar(0, 0, 0, 0));
  img = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
  EXPECT_EQ(img.at<cv::Vec4b>(10, 10), cv::Vec4b(0, 0, 0, 0));
  EXPECT_EQ(img.at<cv::Vec4b>(10, 30)[3], 60);
}

TEST(Render, DownscaledFineDetailDoesNotAlias) {
  // One-texel black/white stripes shrunk 4x: every pixel is mid grey (the
  // mip level's average), not a black or white moire.
  cv::Mat tex(64, 64, CV_8UC4, cv::Scalar(0, 0, 0, 255));
  for (int x = 0; x < 64; x += 2) tex.col(x).setTo(cv::Scalar(255, 255, 255, 255));
  const RenderTexture t = prepareTexture(tex);
  ASSERT_GE(t.levels.size(), 2u);
  EXPECT_EQ(t.levels[0].width, 32);
  EXPECT_EQ(t.levels[1].height, 16);
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 0, 64, 64, 4, 4, 0.2, 7, V, F);
  RenderOptions opt;
  opt.width = opt.height = 16;
  opt.view << 0.25, 0, 0, 0, 0.25, 0;
  const cv::Mat img = renderMesh(V, F, V, Eigen::VectorXd(), t, opt);
  for (int y = 1; y < 15; ++y)
    for (int x = 1; x < 15; ++x) {
      const cv::Vec4b p = img.at<cv::Vec4b>(y, x);
      ASSERT_EQ(p[3], 255);
      ASSERT_NEAR(p[0], 128, 2) << x << "," << y;
    }
  // Odd sizes: the last level is 1x1, the mean colour.
  const RenderTexture odd = prepareTexture(cv::Mat(5, 3, CV_8UC3, cv::Scalar(9, 99, 199)));
  ASSERT_EQ(odd.levels.size(), 3u);  // 2x3, 1x2, 1x1
  EXPECT_EQ(odd.levels.back().width, 1);
  EXPECT_EQ(odd.levels.back().height, 1);
  EXPECT_EQ(odd.levels.back().bgraPremultiplied[1], 99 * 257);
}

namespace {

// A deliberately simple renderer that follows the contract in render.h
// literally, one coverage sample at a time: vertices snapped to 1/256 of a
// sample, exact edge functions with the top-left rule, nearest-texel
// transparency test at level 0, the two largest (z, -index) per sample,
// shading at the pixel centre per distinct (front, behind) pair from the
// mip level, front over behind, averaged, composited, straight alpha.
cv::Mat referenceRender(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                        const Eigen::VectorXd& z, const RenderTexture& tex, const RenderOptions& opt) {
  const int s = opt.samples, ws = opt.width * s, hs = opt.height * s;
  struct RefTri {
    int64_t X[3], Y[3];
    int v[3];
    bool ok = false;
  };
  std::vector<RefTri> tris(static_cast<size_t>(F.rows()));
  for (int f = 0; f < F.rows(); ++f) {
    RefTri& t = tris[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k) {
      t.v[k] = F(f, k);
      const Eigen::Vector2d p = opt.view * V.row(t.v[k]).transpose().homogeneous();
      t.X[k] = std::llround(p.x() * s * 256);
      t.Y[k] = std::llround(p.y() * s * 256);
    }
    const int64_t area = (t.X[1] - t.X[0]) * (t.Y[2] - t.Y[0]) - (t.Y[1] - t.Y[0]) * (t.X[2] - t.X[0]);
    if (area == 0) continue;
    if (area < 0) {
      std::swap(t.X[1], t.X[2]);
      std::swap(t.Y[1], t.Y[2]);
      std::swap(t.v[1], t.v[2]);
    }
    t.ok = true;
  }
  // Barycentric weights of a point (in fixed-point sample units) in triangle t.
  auto bary = [](const RefTri& t, double px, double py, double w[3]) {
    const double x0 = t.X[0], y0 = t.Y[0], x1 = t.X[1], y1 = t.Y[1], x2 = t.X[2], y2 = t.Y[2];
    const double a = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
    w[1] = ((px - x0) * (y2 - y0) - (py - y0) * (x2 - x0)) / a;
    w[2] = ((x1 - x0) * (py - y0) - (y1 - y0) * (px - x0)) / a;
    w[0] = 1 - w[1] - w[2];
  };
  auto covers = [](const RefTri& t, int64_t px, int64_t py) {
    for (int k = 0; k < 3; ++k) {
      const int n = (k + 1) % 3;
      const int64_t dx = t.X[n] - t.X[k], dy = t.Y[n] - t.Y[k];
      const int64_t e = dx * (py - t.Y[k]) - dy * (px - t.X[k]);
      const bool owns = dy < 0 || (dy == 0 && dx > 0);
      if (e < (owns ? 0 : 1)) return false;
    }
    return true;
  };
  // Mip level and bilinear lookup (premultiplied, 0..65535).
  const double det = std::abs(opt.view(0, 0) * opt.view(1, 1) - opt.view(0, 1) * opt.view(1, 0));
  const double r = 1 / std::sqrt(det);
  int L = r >= 2 ? static_cast<int>(std::floor(std::log2(r))) : 0;
  L = std::min<int>(L, static_cast<int>(tex.levels.size()));
  const int lw = L == 0 ? tex.width : tex.levels[L - 1].width, lh = L == 0 ? tex.height : tex.levels[L - 1].height;
  const uint16_t* ld = L == 0 ? tex.bgraPremultiplied.data() : tex.levels[L - 1].bgraPremultiplied.data();
  auto fetch = [&](double u, double v, double out[4]) {
    const double x = u / (1 << L) - 0.5, y = v / (1 << L) - 0.5;
    const int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
    const double fx = x - ix, fy = y - iy;
    for (int c = 0; c < 4; ++c) out[c] = 0;
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const int tx = std::clamp(ix + dx, 0, lw - 1), ty = std::clamp(iy + dy, 0, lh - 1);
        const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
        for (int c = 0; c < 4; ++c) out[c] += w * ld[(static_cast<size_t>(ty) * lw + tx) * 4 + c];
      }
  };
  auto attr = [&](const RefTri& t, double px, double py, double& u, double& v, double& depth) {
    double w[3];
    bary(t, px, py, w);
    u = v = depth = 0;
    for (int k = 0; k < 3; ++k) {
      u += w[k] * UV(t.v[k], 0);
      v += w[k] * UV(t.v[k], 1);
      depth += w[k] * (z.size() ? z(t.v[k]) : 0.0);
    }
  };
  std::vector<std::pair<int, int>> layers(static_cast<size_t>(ws) * hs, {-1, -1});  // (front, behind)
  for (int j = 0; j < hs; ++j)
    for (int i = 0; i < ws; ++i) {
      const int64_t px = int64_t(i) * 256 + 128, py = int64_t(j) * 256 + 128;
      std::pair<float, int> best(-INFINITY, -1), second(-INFINITY, -1);  // (z, index); larger z, then lower index
      auto better = [](const std::pair<float, int>& a, const std::pair<float, int>& b) {
        return b.second < 0 || a.first > b.first || (a.first == b.first && a.second < b.second);
      };
      for (size_t f = 0; f < tris.size(); ++f) {
        const RefTri& t = tris[f];
        if (!t.ok || !covers(t, px, py)) continue;
        double u, v, depth;
        attr(t, double(px), double(py), u, v, depth);
        const int tx = std::clamp(static_cast<int>(u), 0, tex.width - 1);
        const int ty = std::clamp(static_cast<int>(v), 0, tex.height - 1);
        if (u >= 0 && v >= 0 && tex.alpha[static_cast<size_t>(ty) * tex.width + tx] <= opt.alphaCutoff) continue;
        if (u < 0 || v < 0) {  // clamped to texel 0
          const int cx = u < 0 ? 0 : tx, cy = v < 0 ? 0 : ty;
          if (tex.alpha[static_cast<size_t>(cy) * tex.width + cx] <= opt.alphaCutoff) continue;
        }
        const std::pair<float, int> cand(static_cast<float>(depth), static_cast<int>(f));
        if (better(cand, best)) {
          second = best;
          best = cand;
        } else if (better(cand, second)) {
          second = cand;
        }
      }
      layers[static_cast<size_t>(j) * ws + i] = {best.second, second.second};
    }
  cv::Mat out(opt.height, opt.width, CV_8UC4);
  for (int y = 0; y < opt.height; ++y)
    for (int x = 0; x < opt.width; ++x) {
      const double cx = (x + 0.5) * s * 256, cy = (y + 0.5) * s * 256;
      double acc[4] = {0, 0, 0, 0};
      for (int b = 0; b < s; ++b)
        for (int a = 0; a < s; ++a) {
          const auto [front, behind] = layers[static_cast<size_t>(y * s + b) * ws + x * s + a];
          if (front < 0) continue;
          double c[4], d[4], u, v, depth;
          attr(tris[front], cx, cy, u, v, depth);
          fetch(u, v, c);
          if (behind >= 0) {
            attr(tris[behind], cx, cy, u, v, depth);
            fetch(u, v, d);
            for (int k = 0; k < 4; ++k) c[k] += (1 - c[3] / 65535) * d[k];
          }
          for (int k = 0; k < 4; ++k) acc[k] += c[k] / (s * s);
        }
      if (!opt.transparent) {
        const cv::Scalar& bg = opt.backgroundColor;
        const double ka = bg[3] / 255 * 257;
        const double bgp[4] = {bg[0] * ka, bg[1] * ka, bg[2] * ka, bg[3] * 257};
        for (int k = 0; k < 4; ++k) acc[k] += (1 - acc[3] / 65535) * bgp[k];
      }
      cv::Vec4b& p = out.at<cv::Vec4b>(y, x);
      if (acc[3] <= 0) {
        p = cv::Vec4b(0, 0, 0, 0);
        continue;
      }
      for (int k = 0; k < 3; ++k) p[k] = cv::saturate_cast<uint8_t>(acc[k] * 255 / acc[3]);
      p[3] = cv::saturate_cast<uint8_t>(acc[3] / 257);
    }
  return out;
}

}  // namespace

TEST(Render, MatchesAPlainPerSampleReference) {
  // Two overlapping textured sheets at crossing depths (the second one
  // rotated, partly in front and partly behind), a texture with transparent
  // holes and soft alpha, drawn straight, enlarged and shrunk (mip level),
  // with 1, 2 and 3 samples per axis.
  cv::Mat texBgra = randomTexture(96, 80, true, 31);
  cv::GaussianBlur(texBgra, texBgra, cv::Size(5, 5), 1.2);
  for (int y = 0; y < 80; ++y)
    for (int x = 0; x < 96; ++x) {
      uint8_t& a = texBgra.at<cv::Vec4b>(y, x)[3];
      const double d = std::hypot(x - 60.0, y - 30.0);
      a = d < 9 ? 0 : static_cast<uint8_t>(std::clamp(20.0 * (d - 9), 0.0, 255.0));  // a hole with a soft rim
    }
  const RenderTexture tex = prepareTexture(texBgra);
  Eigen::MatrixX2d Va, Vb;
  Eigen::MatrixX3i Fa, Fb;
  gridMesh(4, 4, 92, 76, 9, 8, 0.35, 12, Va, Fa);
  gridMesh(20, 10, 80, 70, 6, 6, 0.3, 13, Vb, Fb);
  Eigen::MatrixX2d V(Va.rows() + Vb.rows(), 2), UV(Va.rows() + Vb.rows(), 2);
  V << Va, Vb;
  UV << Va, Vb;
  const Eigen::Rotation2Dd rot(0.5);
  for (Eigen::Index v = Va.rows(); v < V.rows(); ++v)
    V.row(v) = (rot * (Vb.row(v - Va.rows()).transpose() - Eigen::Vector2d(50, 40)) + Eigen::Vector2d(52, 38)).transpose();
  Eigen::MatrixX3i F(Fa.rows() + Fb.rows(), 3);
  F << Fa, (Fb.array() + static_cast<int>(Va.rows())).matrix();
  Eigen::VectorXd z(V.rows());
  for (Eigen::Index v = 0; v < V.rows(); ++v) z(v) = v < Va.rows() ? 0.01 * V(v, 0) : 1.0 - 0.02 * (V(v, 1) - 10);
  struct Case {
    double scale;
    int size, samples;
    bool transparent;
  };
  for (const Case& c : {Case{1.0, 100, 2, true}, Case{1.3, 130, 2, false}, Case{0.3, 32, 2, true},
                        Case{1.0, 100, 1, true}, Case{0.45, 48, 3, false}, Case{0.25, 26, 5, true}}) {
    RenderOptions opt;
    opt.width = opt.height = c.size;
    opt.samples = c.samples;
    opt.transparent = c.transparent;
    opt.backgroundColor = cv::Scalar(30, 200, 120, 255);
    opt.view << c.scale, 0.02 * c.scale, 1.3, -0.01 * c.scale, c.scale, 0.7;
    const cv::Mat want = referenceRender(V, F, UV, z, tex, opt);
    for (int threads : {1, 2}) {
      opt.threads = threads;
      const cv::Mat got = renderMesh(V, F, UV, z, tex, opt);
      int within1 = 0, worst = 0;
      for (int y = 0; y < c.size; ++y)
        for (int x = 0; x < c.size; ++x) {
          const cv::Vec4b p = got.at<cv::Vec4b>(y, x), q = want.at<cv::Vec4b>(y, x);
          int d = std::abs(p[3] - q[3]);
          // Straight colour of faint pixels is ill-conditioned: compare premultiplied there.
          for (int k = 0; k < 3; ++k) d = std::max(d, static_cast<int>(std::abs(p[k] * p[3] - q[k] * q[3]) / 255.0 + 0.5));
          worst = std::max(worst, d);
          within1 += d <= 1 ? 1 : 0;
        }
      const double share = within1 / double(c.size * c.size);
      EXPECT_GE(share, 0.999) << "scale " << c.scale << " samples " << c.samples << " threads " << threads;
      EXPECT_LE(worst, 16) << "scale " << c.scale << " samples " << c.samples;
    }
  }
}

TEST(Render, SameInputsSameBytes) {
  const cv::Mat texBgra = randomTexture(64, 64, true, 5);
  const RenderTexture tex = prepareTexture(texBgra);
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(2, 3, 62, 60, 9, 9, 0.35, 4, V, F);
  const Eigen::VectorXd z = V.col(1) / 7.0;
  for (int samples : {1, 2, 3, 4}) {
    RenderOptions opt;
    opt.width = 70;
    opt.height = 67;
    opt.samples = samples;
    MeshRenderer r;
    const cv::Mat a = r.render(V, F, V, z, tex, opt);
    const cv::Mat b = r.render(V, F, V, z, tex, opt);
    opt.threads = 2;
    const cv::Mat c = renderMesh(V, F, V, z, tex, opt);
    ASSERT_EQ(cv::norm(a, b, cv::NORM_INF), 0) << samples;
    ASSERT_EQ(cv::norm(a, c, cv::NORM_INF), 0) << samples;
  }
}

TEST(Render, GenericCodePathEqualsAvx2) {
  // The tile code is built three times (generic, AVX2, AVX-512, picked at
  // run time); all must give the same bytes. (Builds the CPU lacks fall back
  // to the next one.)
  cv::Mat texBgra = randomTexture(90, 70, true, 41);
  cv::GaussianBlur(texBgra, texBgra, cv::Size(5, 5), 1.0);
  for (int y = 0; y < 70; ++y)
    for (int x = 0; x < 90; ++x)
      if (std::hypot(x - 30.0, y - 40.0) < 8) texBgra.at<cv::Vec4b>(y, x)[3] = 0;  // a transparent hole
  const RenderTexture tex = prepareTexture(texBgra);
  Eigen::MatrixX2d Va, Vb;
  Eigen::MatrixX3i Fa, Fb;
  gridMesh(3, 2, 86, 66, 10, 8, 0.35, 21, Va, Fa);
  gridMesh(15, 12, 70, 60, 5, 5, 0.3, 22, Vb, Fb);
  Eigen::MatrixX2d V(Va.rows() + Vb.rows(), 2), UV(Va.rows() + Vb.rows(), 2);
  V << Va, Vb;
  UV << Va, Vb;
  for (Eigen::Index v = Va.rows(); v < V.rows(); ++v) V.row(v) += Eigen::RowVector2d(0.3 * V(v, 1) - 8, -0.2 * V(v, 0) + 9);
  Eigen::MatrixX3i F(Fa.rows() + Fb.rows(), 3);
  F << Fa, (Fb.array() + static_cast<int>(Va.rows())).matrix();
  Eigen::VectorXd z(V.rows());
  for (Eigen::Index v = 0; v < V.rows(); ++v) z(v) = v < Va.rows() ? 0.02 * V(v, 0) : 1.2 - 0.03 * V(v, 1);
  cv::Mat bg(80, 96, CV_8UC3);
  cv::RNG(7).fill(bg, cv::RNG::UNIFORM, 0, 256);
  int compared = 0;
  for (int samples : {1, 2, 3, 4})
    for (int variant = 0; variant < 4; ++variant) {
      RenderOptions opt;
      opt.width = 96;
      opt.height = 80;
      opt.samples = samples;
      if (variant == 1) {  // shrunk (mip level 1), over a colour
        opt.view << 0.48, 0.03, 2, -0.02, 0.5, 3;
        opt.transparent = false;
        opt.backgroundColor = cv::Scalar(20, 120, 220, 200);
      } else if (variant == 2) {  // over a picture, faint texels discarded
        opt.transparent = false;
        opt.backgroundImage = bg;
        opt.alphaCutoff = 90;
      } else if (variant == 3) {  // enlarged, depth per triangle, two threads
        opt.view << 1.3, 0, -10, 0, 1.25, -6;
        opt.depth = DepthInterpolation::PerTriangle;
        opt.threads = 2;
      }
      MeshRenderer r;
      const cv::Mat best = r.render(V, F, UV, z, tex, opt);  // AVX-512 where the CPU has it
      const bool was512 = detail::setRenderAvx512Allowed(false);
      const cv::Mat avx2 = r.render(V, F, UV, z, tex, opt);
      const bool was = detail::setRenderAvx2Allowed(false);
      const cv::Mat generic = r.render(V, F, UV, z, tex, opt);
      detail::setRenderAvx2Allowed(was);
      detail::setRenderAvx512Allowed(was512);
      EXPECT_TRUE(was);
      EXPECT_TRUE(was512);
      ASSERT_EQ(maxAbsDiff(best, generic), 0) << "samples " << samples << " variant " << variant;
      ASSERT_EQ(maxAbsDiff(avx2, generic), 0) << "samples " << samples << " variant " << variant;
      compared += cv::countNonZero(best.reshape(1)) > 0 ? 1 : 0;
    }
  EXPECT_EQ(compared, 16);  // every case drew something
}

TEST(Render, EdgesThroughSampleCentresFollowTheTopLeftRule) {
  // A grid whose outline and inner lines pass exactly through sample centres
  // (at 2x2 and 1x1 samples): which of those samples are drawn is decided by
  // the top-left rule alone, and the renderer must agree with the reference.
  const RenderTexture tex = prepareTexture(randomTexture(64, 48, false, 17));
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(5.25, 4.75, 45.25, 36.75, 8, 8, 0, 1, V, F);  // cells 5 x 4 px
  for (int samples : {1, 2}) {
    RenderOptions opt;
    opt.width = 52;
    opt.height = 44;
    opt.samples = samples;
    if (samples == 1) opt.view << 1, 0, 0.25, 0, 1, -0.25;  // outline on pixel centres
    const cv::Mat want = referenceRender(V, F, V, Eigen::VectorXd(), tex, opt);
    const cv::Mat got = renderMesh(V, F, V, Eigen::VectorXd(), tex, opt);
    EXPECT_LE(maxAbsDiff(got, want), 1) << samples;
    // The outline's samples: the top and left edges are drawn, the bottom and
    // right ones not. 2x2: the left edge x = 5.25 holds pixel 5's left
    // samples, the top edge y = 4.75 pixel row 4's lower ones, and so on.
    EXPECT_EQ(got.at<cv::Vec4b>(20, 5)[3], 255) << samples;           // left
    EXPECT_EQ(got.at<cv::Vec4b>(4, 20)[3], samples == 1 ? 255 : 128);  // top
    EXPECT_EQ(got.at<cv::Vec4b>(20, 45)[3], 0) << samples;            // right
    EXPECT_EQ(got.at<cv::Vec4b>(36, 20)[3], samples == 1 ? 0 : 128) << samples;  // bottom
  }
}
