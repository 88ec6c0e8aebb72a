// Pictures to look at: skeletons over images, mask outlines, mesh wireframes,
// weight heat maps and contact sheets. Used by --debug, the demo and the
// README's figures. Inputs and outputs are 8-bit BGR images (BGRA inputs are
// composited over white). Coordinates: pixels, (x, y), y down.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace sketchanim {

/// BGRA or BGR or grey -> BGR, transparent parts composited over `paper`
/// (the drawing as it looks on a page; its colour channels where opaque).
cv::Mat compositeOnPaper(const cv::Mat& image, const cv::Scalar& paper = cv::Scalar(255, 255, 255));

/// Bones as lines, joints as discs; joints with visible[j] == false drawn as
/// hollow squares. visible may be empty (all visible). Draws on a copy.
cv::Mat drawSkeleton(const cv::Mat& image, const Eigen::MatrixX2d& joints, const Eigen::MatrixX2i& bones,
                     const std::vector<bool>& visible = {}, const cv::Scalar& colour = cv::Scalar(40, 180, 40));

/// A closed polygon (#P by 2) drawn on a copy.
cv::Mat drawPolygon(const cv::Mat& image, const Eigen::MatrixX2d& polygon, const cv::Scalar& colour,
                    int thickness = 1);

/// The mask over an image (copy): outside the mask the image is mixed half
/// and half with a grey blue, the mask's edge is drawn in red, and when
/// `boundary` is given its points are drawn as dots on it.
cv::Mat drawMaskOverlay(const cv::Mat& image, const cv::Mat& mask, const Eigen::MatrixX2d& boundary = {});

/// The triangle mesh's edges over an image (copy).
cv::Mat drawMesh(const cv::Mat& image, const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                 const cv::Scalar& colour = cv::Scalar(200, 80, 0));

/// One weight column as a heat map over the mesh (blue 0 -> red 1), the bone drawn on top.
cv::Mat drawWeights(const cv::Size& size, const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                    const Eigen::VectorXd& w, const Eigen::Vector2d& boneA, const Eigen::Vector2d& boneB);

/// Tiles images (any mix of BGR/BGRA/grey) into a grid `columns` wide, each
/// scaled to fit a cell of cellWidth pixels wide (height by the first image's aspect).
cv::Mat contactSheet(const std::vector<cv::Mat>& images, int columns, int cellWidth,
                     const std::vector<std::string>& labels = {});

}  // namespace sketchanim
