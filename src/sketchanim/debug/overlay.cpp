#include "sketchanim/debug/overlay.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace sketchanim {

cv::Mat compositeOnPaper(const cv::Mat& image, const cv::Scalar& paper) {
  cv::Mat out;
  if (image.channels() == 1) {
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  } else if (image.channels() == 3) {
    out = image.clone();
  } else {
    out.create(image.size(), CV_8UC3);
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        const cv::Vec4b& p = image.at<cv::Vec4b>(y, x);
        double a = p[3] / 255.0;
        cv::Vec3b& q = out.at<cv::Vec3b>(y, x);
        for (int c = 0; c < 3; ++c) q[c] = cv::saturate_cast<uchar>(p[c] * a + paper[c] * (1 - a));
      }
  }
  return out;
}

namespace {
cv::Point2d pt(const Eigen::MatrixX2d& P, int i) { return {P(i, 0), P(i, 1)}; }
// Subpixel drawing: OpenCV takes fixed-point coordinates with `shift` bits.
constexpr int kShift = 4;
cv::Point fix(const cv::Point2d& p) {
  return {static_cast<int>(std::lround(p.x * (1 << kShift))), static_cast<int>(std::lround(p.y * (1 << kShift)))};
}
int lineWidth(const cv::Mat& img) { return std::max(1, static_cast<int>(std::lround(std::max(img.cols, img.rows) / 300.0))); }
}  // namespace

cv::Mat drawSkeleton(const cv::Mat& image, const Eigen::MatrixX2d& joints, const Eigen::MatrixX2i& bones,
                     const std::vector<bool>& visible, const cv::Scalar& colour) {
  cv::Mat out = compositeOnPaper(image);
  int w = lineWidth(out);
  for (int b = 0; b < bones.rows(); ++b)
    cv::line(out, fix(pt(joints, bones(b, 0))), fix(pt(joints, bones(b, 1))), colour, w + 1, cv::LINE_AA, kShift);
  for (int j = 0; j < joints.rows(); ++j) {
    bool vis = visible.empty() || visible[j];
    cv::Point c = fix(pt(joints, j));
    int r = (2 * w + 2) << kShift;
    if (vis) {
      cv::circle(out, c, r, cv::Scalar(0, 0, 0), -1, cv::LINE_AA, kShift);
      cv::circle(out, c, r * 2 / 3, cv::Scalar(255, 255, 255), -1, cv::LINE_AA, kShift);
    } else {
      cv::rectangle(out, c - cv::Point(r, r), c + cv::Point(r, r), cv::Scalar(0, 0, 255), w, cv::LINE_AA, kShift);
    }
  }
  return out;
}

cv::Mat drawPolygon(const cv::Mat& image, const Eigen::MatrixX2d& polygon, const cv::Scalar& colour, int thickness) {
  cv::Mat out = compositeOnPaper(image);
  std::vector<cv::Point> pts;
  for (int i = 0; i < polygon.rows(); ++i) pts.push_back(fix(pt(polygon, i)));
  if (!pts.empty()) cv::polylines(out, pts, true, colour, thickness, cv::LINE_AA, kShift);
  return out;
}

cv::Mat drawMaskOverlay(const cv::Mat& image, const cv::Mat& mask, const Eigen::MatrixX2d& boundary) {
  cv::Mat out = compositeOnPaper(image);
  for (int y = 0; y < out.rows; ++y) {
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    const uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < out.cols; ++x)
      if (!m[x]) o[x] = cv::Vec3b(static_cast<uchar>((o[x][0] + 210) / 2), static_cast<uchar>((o[x][1] + 140) / 2),
                                  static_cast<uchar>((o[x][2] + 110) / 2));
  }
  std::vector<std::vector<cv::Point>> edges;
  cv::findContours(mask.clone(), edges, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  cv::drawContours(out, edges, -1, cv::Scalar(0, 0, 220), 1, cv::LINE_8);
  const int r = (lineWidth(out) + 1) << kShift;
  for (int i = 0; i < boundary.rows(); ++i) cv::circle(out, fix(pt(boundary, i)), r, cv::Scalar(0, 140, 0), -1, cv::LINE_AA, kShift);
  return out;
}

cv::Mat drawMesh(const cv::Mat& image, const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const cv::Scalar& colour) {
  cv::Mat out = compositeOnPaper(image);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      cv::line(out, fix(pt(V, F(f, k))), fix(pt(V, F(f, (k + 1) % 3))), colour, 1, cv::LINE_AA, kShift);
  return out;
}

cv::Mat drawWeights(const cv::Size& size, const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                    const Eigen::VectorXd& w, const Eigen::Vector2d& boneA, const Eigen::Vector2d& boneB) {
  cv::Mat out(size, CV_8UC3, cv::Scalar(255, 255, 255));
  // Per-pixel barycentric interpolation of the weight, coloured with a jet-like ramp.
  cv::Mat value(size, CV_8UC1, cv::Scalar(0)), inside(size, CV_8UC1, cv::Scalar(0));
  for (int f = 0; f < F.rows(); ++f) {
    Eigen::Vector2d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (std::abs(det) < 1e-12) continue;
    int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    int x1 = std::min(size.width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    int y1 = std::min(size.height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        Eigen::Vector2d p(x + 0.5, y + 0.5);
        double l1 = ((p.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (p.y() - a.y())) / det;
        double l2 = ((b.x() - a.x()) * (p.y() - a.y()) - (p.x() - a.x()) * (b.y() - a.y())) / det;
        double l0 = 1 - l1 - l2;
        if (l0 < -1e-9 || l1 < -1e-9 || l2 < -1e-9) continue;
        double v = l0 * w(F(f, 0)) + l1 * w(F(f, 1)) + l2 * w(F(f, 2));
        value.at<uchar>(y, x) = cv::saturate_cast<uchar>(v * 255.0);
        inside.at<uchar>(y, x) = 255;
      }
  }
  cv::Mat colour;
  cv::applyColorMap(value, colour, cv::COLORMAP_JET);
  colour.copyTo(out, inside);
  cv::line(out, fix({boneA.x(), boneA.y()}), fix({boneB.x(), boneB.y()}), cv::Scalar(255, 255, 255),
           lineWidth(out) + 2, cv::LINE_AA, kShift);
  cv::line(out, fix({boneA.x(), boneA.y()}), fix({boneB.x(), boneB.y()}), cv::Scalar(0, 0, 0), lineWidth(out),
           cv::LINE_AA, kShift);
  return out;
}

cv::Mat contactSheet(const std::vector<cv::Mat>& images, int columns, int cellWidth,
                     const std::vector<std::string>& labels) {
  if (images.empty()) return cv::Mat(1, 1, CV_8UC3, cv::Scalar(255, 255, 255));
  columns = std::max(1, std::min(columns, static_cast<int>(images.size())));
  const cv::Mat& first = images[0];
  int cellHeight = std::max(1, static_cast<int>(std::lround(cellWidth * first.rows / double(first.cols))));
  int rows = (static_cast<int>(images.size()) + columns - 1) / columns;
  const int pad = 4;
  cv::Mat sheet((cellHeight + pad) * rows + pad, (cellWidth + pad) * columns + pad, CV_8UC3, cv::Scalar(235, 235, 235));
  for (int i = 0; i < static_cast<int>(images.size()); ++i) {
    cv::Mat bgr = compositeOnPaper(images[i]);
    double s = std::min(cellWidth / double(bgr.cols), cellHeight / double(bgr.rows));
    cv::Mat scaled;
    cv::resize(bgr, scaled, cv::Size(std::max(1, int(bgr.cols * s)), std::max(1, int(bgr.rows * s))), 0, 0,
               s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    int cx = pad + (i % columns) * (cellWidth + pad) + (cellWidth - scaled.cols) / 2;
    int cy = pad + (i / columns) * (cellHeight + pad) + (cellHeight - scaled.rows) / 2;
    scaled.copyTo(sheet(cv::Rect(cx, cy, scaled.cols, scaled.rows)));
    if (i < static_cast<int>(labels.size()) && !labels[i].empty())
      cv::putText(sheet, labels[i], cv::Point(cx + 4, cy + 16), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                  cv::LINE_AA);
  }
  return sheet;
}

}  // namespace sketchanim
