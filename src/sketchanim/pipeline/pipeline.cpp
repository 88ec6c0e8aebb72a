#include "sketchanim/pipeline/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <future>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "sketchanim/geometry/contour.h"
#include "sketchanim/rig/depth.h"
#include "sketchanim/core/error.h"
#include "sketchanim/rig/lbs.h"
#include "sketchanim/rig/mesh_quality.h"
#include "sketchanim/render/render.h"
#include "sketchanim/segment/segment.h"
#include "sketchanim/tracking/track_loop.h"

namespace sketchanim {

MemoryFrameSource::MemoryFrameSource(std::vector<cv::Mat> framesBgr, double fps)
    : frames_(std::move(framesBgr)), fps_(fps) {}

bool MemoryFrameSource::read(cv::Mat& bgr) {
  if (next_ >= frames_.size()) return false;
  bgr = frames_[next_++];
  return true;
}
int MemoryFrameSource::width() const { return frames_.empty() ? 0 : frames_[0].cols; }
int MemoryFrameSource::height() const { return frames_.empty() ? 0 : frames_[0].rows; }

namespace {

using Clock = std::chrono::steady_clock;
using Src = PipelineInputError::Input;

class StageTimer {
 public:
  StageTimer(std::vector<StageTiming>& out, std::string stage) : out_(out), stage_(std::move(stage)) {}
  ~StageTimer() { stop(); }
  void stop() {
    if (done_) return;
    done_ = true;
    out_.push_back({stage_, std::chrono::duration<double, std::milli>(Clock::now() - start_).count()});
  }

 private:
  std::vector<StageTiming>& out_;
  std::string stage_;
  Clock::time_point start_ = Clock::now();
  bool done_ = false;
};

double boneAngle(const Eigen::MatrixX2d& J, int a, int b) {
  Eigen::Vector2d d = J.row(b) - J.row(a);
  return std::atan2(d.y(), d.x());
}

/// A stage's numbers must be finite before they are used or written: a NaN or
/// an infinity means a degenerate input the stage did not handle (or a bug),
/// and ends the run with a clear message instead of reaching an output file.
void requireFinite(bool finite, const std::string& what) {
  if (!finite)
    throw std::runtime_error("numerical failure: " + what +
                             " has values that are not finite numbers (a degenerate skeleton or drawing?)");
}

// Sampled frames for the still-camera background model: frame0 (already
// read; the video is positioned after it) and every step-th frame after it.
// Leaves the video positioned after frame 0 again.
std::vector<cv::Mat> sampleFrames(FrameSource& video, const cv::Mat& frame0, int count) {
  std::vector<cv::Mat> out;
  int n = video.frameCount();
  if (count <= 1 || n <= 2) return out;
  int step = std::max(1, n / count);
  out.push_back(frame0.clone());
  cv::Mat f;
  // Stops after the last sample: the rest of the video is not decoded.
  for (int i = 1; static_cast<int>(out.size()) < count && video.read(f); ++i)
    if (i % step == 0) out.push_back(f.clone());
  video.rewind();
  video.read(f);  // frame 0 again
  return out;
}

// Renders the odd frames 1, 3, 5, ... of a sequence on its own thread, at most
// two frames ahead of the consumer, which takes them in order with take().
// An exception thrown while rendering is rethrown by take(); destroying the
// worker stops and joins the thread.
class OddFrameWorker {
 public:
  using RenderFn = std::function<cv::Mat(MeshRenderer&, Eigen::MatrixX2d&, int)>;
  OddFrameWorker() = default;
  OddFrameWorker(const OddFrameWorker&) = delete;
  OddFrameWorker& operator=(const OddFrameWorker&) = delete;
  ~OddFrameWorker() {
    {
      std::lock_guard<std::mutex> lock(m_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  void start(int frames, RenderFn fn) {
    thread_ = std::thread([this, frames, fn = std::move(fn)] {
      MeshRenderer renderer;
      Eigen::MatrixX2d V;
      for (int k = 1; k < frames; k += 2) {
        {
          std::unique_lock<std::mutex> lock(m_);
          cv_.wait(lock, [&] { return stop_ || ready_.size() < 2; });
          if (stop_) return;
        }
        cv::Mat frame;
        try {
          frame = fn(renderer, V, k);
        } catch (...) {
          std::lock_guard<std::mutex> lock(m_);
          error_ = std::current_exception();
          cv_.notify_all();
          return;
        }
        std::lock_guard<std::mutex> lock(m_);
        ready_.emplace_back(k, std::move(frame));
        cv_.notify_all();
      }
    });
  }
  bool running() const { return thread_.joinable(); }
  cv::Mat take(int k) {
    std::unique_lock<std::mutex> lock(m_);
    cv_.wait(lock, [&] { return error_ || (!ready_.empty() && ready_.front().first == k); });
    if (error_) std::rethrow_exception(error_);
    cv::Mat frame = std::move(ready_.front().second);
    ready_.pop_front();
    cv_.notify_all();
    return frame;
  }

 private:
  std::thread thread_;
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<std::pair<int, cv::Mat>> ready_;
  std::exception_ptr error_;
  bool stop_ = false;
};

// Joint positions at fractional video frame t (linear between neighbours).
Eigen::MatrixX2d poseAt(const std::vector<Eigen::MatrixX2d>& poses, double t) {
  int last = static_cast<int>(poses.size()) - 1;
  t = std::clamp(t, 0.0, static_cast<double>(last));
  int i = static_cast<int>(std::floor(t));
  if (i >= last) return poses[last];
  double a = t - i;
  return (1 - a) * poses[i] + a * poses[i + 1];
}

}  // namespace

PipelineResult animate(const PipelineInput& input, FrameSource& video, const PipelineOptions& options,
                       const BeginFn& begin, const FrameSink& sink, const ProgressFn& progressFn) {
  auto progress = [&](const std::string& stage, double f) {
    if (progressFn) progressFn(stage, f);
  };
  const auto runStart = Clock::now();
  PipelineResult r;
  if (input.sketch.empty() || input.sketch.type() != CV_8UC4) throw PipelineInputError(Src::Sketch, "the sketch is empty");
  if (std::string p = skeletonProblem(input.videoSkeleton); !p.empty()) throw PipelineInputError(Src::Skeleton, p);
  for (const auto& w : skeletonWarnings(input.videoSkeleton)) r.warnings.push_back("skeleton: " + w);

  // Frame 0.
  cv::Mat frame0;
  if (!video.read(frame0) || frame0.empty()) throw PipelineInputError(Src::Video, "the video has no frames");
  if (std::string p = jointOutsideImage(input.videoSkeleton, frame0.cols, frame0.rows); !p.empty())
    throw PipelineInputError(Src::Skeleton, p + " of the video frame");

  // 1. Sketch segmentation and boundary (on a second thread while the frame is segmented).
  struct SketchSide {
    cv::Mat mask;
    std::string method;
    Eigen::MatrixX2d boundary;
    std::vector<std::string> warnings;
    double ms = 0;
  };
  auto segmentSketchSide = [&input]() {
    auto start = Clock::now();
    SketchSide out;
    if (!input.sketchMask.empty()) {
      out.mask = input.sketchMask > 127;
      out.method = "user";
    } else {
      SegmentResult s = segmentSketch(input.sketch, input.sketchHasAlpha);
      if (s.status != SegmentStatus::Ok) throw PipelineInputError(Src::Sketch, "no drawing found: " + s.message);
      out.mask = s.mask;
      out.method = s.method;
      for (auto& w : s.warnings) out.warnings.push_back("sketch: " + w);
    }
    ContourResult c = traceBoundary(out.mask);
    if (c.status != ContourStatus::Ok) throw PipelineInputError(Src::Sketch, "the drawing has no usable outline: " + c.message);
    out.boundary = c.polygon;
    out.ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return out;
  };
  const bool parallel = options.threads >= 2;
  progress("segment", 0);
  std::future<SketchSide> sketchSide = std::async(parallel ? std::launch::async : std::launch::deferred, segmentSketchSide);

  // 2. Frame segmentation and boundary (needed for mapping and for the tracker's points).
  {
    StageTimer t(r.timings, "segment_frame");
    if (!input.videoMask.empty()) {
      r.frameMask = input.videoMask > 127;
      r.frameMaskMethod = "user";
    } else {
      std::vector<cv::Mat> samples;
      if (options.backgroundSamples > 0) {
        samples = sampleFrames(video, frame0, options.backgroundSamples);
      }
      SegmentResult s = segmentFrame(frame0, input.videoSkeleton, samples, options.frameSegment);
      if (s.status != SegmentStatus::Ok) throw PipelineInputError(Src::Video, "no character found on the first frame: " + s.message);
      r.frameMask = s.mask;
      r.frameMaskMethod = s.method;
      for (auto& w : s.warnings) r.warnings.push_back("video frame: " + w);
    }
    ContourResult c = traceBoundary(r.frameMask);
    if (c.status != ContourStatus::Ok)
      throw PipelineInputError(Src::Video, "the character on the first frame has no usable outline: " + c.message);
    r.videoBoundary = c.polygon;
  }

  {
    SketchSide side = sketchSide.get();
    r.timings.push_back({"segment_sketch", side.ms});
    r.sketchMask = std::move(side.mask);
    r.sketchMaskMethod = std::move(side.method);
    r.sketchBoundary = std::move(side.boundary);
    r.warnings.insert(r.warnings.begin(), side.warnings.begin(), side.warnings.end());
  }

  // 3-5, 7-8. Skeleton mapping and pose matching.
  r.root = chooseRoot(input.videoSkeleton);
  TreeOrder order = bfsOrder(input.videoSkeleton, r.root);
  {
    StageTimer t(r.timings, "map");
    progress("map skeleton", 0);
    if (input.sketchSkeleton) {
      const Skeleton& ks = *input.sketchSkeleton;
      if (ks.jointCount() != input.videoSkeleton.jointCount() || ks.bones != input.videoSkeleton.bones)
        throw PipelineInputError(Src::SketchSkeleton, "does not have the video skeleton's joints and bones");
      r.restSkeleton = ks;
      r.sketchSkeleton = ks;
      r.sketchSkeleton.joints = matchPose(ks.joints, input.videoSkeleton.joints, input.videoSkeleton, order);
    } else {
      r.mapping = mapSkeletonToSketch(input.videoSkeleton, r.videoBoundary, r.sketchBoundary, options.mapping);
      if (r.mapping.status == MappingStatus::Failed)
        throw PipelineInputError(Src::Sketch, "the skeleton could not be mapped onto the drawing: " + r.mapping.message);
      for (auto& w : r.mapping.warnings) r.warnings.push_back("mapping: " + w);
      r.restSkeleton = r.mapping.mapped;
      r.sketchSkeleton = r.mapping.poseMatched;
    }
    for (Skeleton* k : {&r.restSkeleton, &r.sketchSkeleton}) {
      k->imageWidth = input.sketch.cols;
      k->imageHeight = input.sketch.rows;
    }
    requireFinite(r.restSkeleton.joints.allFinite() && r.sketchSkeleton.joints.allFinite(), "the sketch skeleton");
  }

  // 11-12. Mesh and weights: they need only the rest skeleton, so they are
  // built on a second thread while the video is tracked.
  struct Rig {
    MeshResult meshInfo;
    BbwResult weights;
    double meshMs = 0, weightsMs = 0;
  };
  auto buildRig = [&r, &options]() {
    Rig out;
    auto start = Clock::now();
    out.meshInfo = buildMesh(r.sketchBoundary, r.restSkeleton, options.mesh);
    if (out.meshInfo.status == MeshResult::Status::Error)
      throw PipelineInputError(Src::Sketch, "the drawing could not be meshed: " + out.meshInfo.message);
    auto mid = Clock::now();
    out.meshMs = std::chrono::duration<double, std::milli>(mid - start).count();
    const Mesh& mesh = out.meshInfo.mesh;
    out.weights = boundedBiharmonicWeights(mesh.V, mesh.F, r.restSkeleton.joints, r.restSkeleton.bones, options.bbw);
    if (out.weights.status == BbwStatus::Error)
      throw PipelineInputError(Src::Sketch, "skinning weights failed: " + out.weights.message);
    out.weightsMs = std::chrono::duration<double, std::milli>(Clock::now() - mid).count();
    return out;
  };
  std::future<Rig> rig = std::async(parallel ? std::launch::async : std::launch::deferred, buildRig);

  // 6. Tracking, streamed frame by frame.
  {
    StageTimer t(r.timings, "track");
    int index = 0;
    auto nextFrame = [&](cv::Mat& frame) {
      if (!video.read(frame)) return false;
      ++index;
      if (frame.size() != frame0.size())
        throw PipelineInputError(Src::Video, "frame " + std::to_string(index) + " has another size than frame 0");
      return true;
    };
    const int expected = std::max(1, video.frameCount());
    auto onStep = [&](int f, const TrackStep& s) {
      requireFinite(s.positions.allFinite(), "the tracks of frame " + std::to_string(f));
      progress("track", std::min(1.0, (f + 1) / static_cast<double>(expected)));
    };
    r.tracks = trackVideo(input.videoSkeleton, frame0, r.frameMask, video.fps() > 0 ? video.fps() : 24.0, nextFrame,
                          options.track, onStep);
    progress("track", 1);
  }
  const int videoFrames = r.tracks.frameCount();

  // 9. Motion transfer.
  std::vector<Eigen::MatrixX2d> motion;
  {
    StageTimer t(r.timings, "motion");
    MotionResult m = transferMotion(r.sketchSkeleton.joints, r.tracks.positions, input.videoSkeleton, order,
                                    options.motion);
    motion = std::move(m.frames);
    for (const auto& pose : motion) requireFinite(pose.allFinite(), "the transferred motion");
    if (m.clampedEdges > 0)
      r.warnings.push_back("motion: " + std::to_string(m.clampedEdges) + " bone lengths clamped");
  }

  {
    progress("mesh and weights", 0);
    Rig done = rig.get();
    r.timings.push_back({"mesh", done.meshMs});
    r.timings.push_back({"weights", done.weightsMs});
    r.meshInfo = std::move(done.meshInfo);
    if (r.meshInfo.status == MeshResult::Status::Warning) r.warnings.push_back("mesh: " + r.meshInfo.message);
    r.mesh = r.meshInfo.mesh;
    r.bbwStatus = done.weights.status;
    if (done.weights.status == BbwStatus::MaxIterations) r.warnings.push_back("weights: " + done.weights.message);
    r.weights = std::move(done.weights.W);
    requireFinite(r.mesh.V.allFinite(), "the mesh");
    requireFinite(r.weights.allFinite(), "the skinning weights");
  }

  // 10. Depth order.
  {
    StageTimer t(r.timings, "depth");
    std::vector<bool> hidden = everHiddenJoints(r.tracks.visible, input.videoSkeleton.jointCount());
    std::vector<std::optional<double>> overrides = input.videoSkeleton.depth;
    if (input.sketchSkeleton && !input.sketchSkeleton->depth.empty()) overrides = input.sketchSkeleton->depth;
    r.jointDepth = jointDepth(order, hidden, overrides);
    Eigen::VectorXd bz = boneDepth(input.videoSkeleton, order, r.jointDepth);
    r.vertexDepth = vertexDepth(r.weights, bz);
    requireFinite(r.vertexDepth.allFinite(), "the depth order");
    // Joints hidden for more than half the clip: one warning each, or one
    // summary line when there are many (a 500-joint skeleton).
    std::vector<std::string> longHidden;
    for (int j = 0; j < input.videoSkeleton.jointCount(); ++j) {
      int hiddenFrames = 0;
      for (int f = 0; f < videoFrames; ++f) hiddenFrames += r.tracks.visible[f][j] ? 0 : 1;
      if (hiddenFrames * 2 > videoFrames)
        longHidden.push_back("joint " + std::to_string(j) + " (" + input.videoSkeleton.names[j] + ") is hidden in " +
                             std::to_string(hiddenFrames) + " of " + std::to_string(videoFrames) + " frames");
    }
    constexpr std::size_t kMaxListed = 6;
    if (longHidden.size() <= kMaxListed) {
      r.warnings.insert(r.warnings.end(), longHidden.begin(), longHidden.end());
    } else {
      r.warnings.push_back(std::to_string(longHidden.size()) + " of " +
                           std::to_string(input.videoSkeleton.jointCount()) +
                           " joints are hidden in more than half of the frames, e.g. " + longHidden.front());
    }
  }

  // Output timing: resample the motion when another fps is asked for.
  r.outputFps = options.fps > 0 ? options.fps : r.tracks.fps;
  {
    double duration = videoFrames / r.tracks.fps;
    r.outputFrames = options.fps > 0 ? std::max(1, static_cast<int>(std::lround(duration * r.outputFps))) : videoFrames;
    r.sketchPoses.reserve(r.outputFrames);
    for (int k = 0; k < r.outputFrames; ++k) {
      double t = options.fps > 0 ? k * r.tracks.fps / r.outputFps : k;
      r.sketchPoses.push_back(poseAt(motion, t));
    }
  }

  // 13. Skinning of every output frame (cheap; keeps only what framing needs).
  LbsDeformer lbs(r.mesh.V, r.weights);
  const Eigen::MatrixX2i& bones = r.sketchSkeleton.bones;
  auto deformFrame = [&](int k, Eigen::MatrixX2d& V) {
    auto T = boneTransforms(r.restSkeleton.joints, r.sketchPoses[k], bones, order, options.boneScale);
    lbs.deform(T, V);
  };
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  {
    StageTimer t(r.timings, "skin");
    Eigen::MatrixX2d V;
    const int nf = static_cast<int>(r.mesh.F.rows());
    const Eigen::VectorXd restArea = triangleSignedAreas(r.mesh.V, r.mesh.F);
    double angleSum = 0;
    long angleCount = 0;
    r.flippedTriangles.assign(r.outputFrames, 0);
    for (int k = 0; k < r.outputFrames; ++k) {
      deformFrame(k, V);
      requireFinite(V.allFinite(), "the skinned mesh of frame " + std::to_string(k));
      lo = lo.cwiseMin(V.colwise().minCoeff().transpose());
      hi = hi.cwiseMax(V.colwise().maxCoeff().transpose());
      const Eigen::VectorXd area = triangleSignedAreas(V, r.mesh.F);
      for (int f = 0; f < nf; ++f) {
        double a = area(f);
        if ((a > 0) != (restArea[f] > 0)) ++r.flippedTriangles[k];
        if (restArea[f] != 0) r.maxTriangleAreaRatio = std::max(r.maxTriangleAreaRatio, std::abs(a / restArea[f]));
      }
    }
    // Bone-angle agreement between the sketch and video skeletons (same clock).
    for (int f = 0; f < videoFrames; ++f)
      for (int b = 0; b < bones.rows(); ++b) {
        double d = boneAngle(motion[f], bones(b, 0), bones(b, 1)) -
                   boneAngle(r.tracks.positions[f], bones(b, 0), bones(b, 1));
        d = std::remainder(d, 2 * M_PI);
        if ((r.tracks.positions[f].row(bones(b, 0)) - r.tracks.positions[f].row(bones(b, 1))).norm() > 1e-6) {
          angleSum += std::abs(d);
          ++angleCount;
        }
      }
    r.meanBoneAngleErrorDeg = angleCount ? angleSum / angleCount * 180.0 / M_PI : 0.0;
  }

  // Framing: the sketch's aspect, the whole animation inside with a margin.
  {
    const int sw = input.sketch.cols, sh = input.sketch.rows;
    int longest = options.size > 0 ? options.size : std::min(1024, std::max(sw, sh));
    double aspect = static_cast<double>(sw) / sh;
    r.outputWidth = aspect >= 1 ? longest : std::max(2, static_cast<int>(std::lround(longest * aspect)));
    r.outputHeight = aspect >= 1 ? std::max(2, static_cast<int>(std::lround(longest / aspect))) : longest;
    Eigen::Vector2d size = (hi - lo).cwiseMax(Eigen::Vector2d(1, 1));
    Eigen::Vector2d centre = 0.5 * (lo + hi);
    double scale = std::min(r.outputWidth / (size.x() * (1 + 2 * options.margin)),
                            r.outputHeight / (size.y() * (1 + 2 * options.margin)));
    r.view << scale, 0, r.outputWidth * 0.5 - scale * centre.x(), 0, scale, r.outputHeight * 0.5 - scale * centre.y();
  }

  // 14. Render and hand each frame to the sink (no sink: nothing to render).
  if (sink) {
    StageTimer t(r.timings, "render");
    if (begin) begin(r.outputWidth, r.outputHeight, r.outputFps);
    // Paper outside the silhouette but inside a boundary triangle stays see-through:
    // the texture's alpha is limited by the (slightly softened) sketch mask.
    RenderTexture texture = prepareTexture(maskedTexture(input.sketch, r.sketchMask));
    RenderOptions ro;
    ro.width = r.outputWidth;
    ro.height = r.outputHeight;
    ro.view = r.view;
    ro.transparent = options.transparent;
    ro.backgroundColor = options.background;
    ro.samples = options.renderSamples;
    if (!options.backgroundImage.empty())
      cv::resize(options.backgroundImage, ro.backgroundImage, cv::Size(r.outputWidth, r.outputHeight), 0, 0,
                 cv::INTER_AREA);
    auto renderFrame = [&](MeshRenderer& renderer, Eigen::MatrixX2d& V, int k) {
      deformFrame(k, V);
      return renderer.render(V, r.mesh.F, r.mesh.V, r.vertexDepth, texture, ro);
    };
    // With two threads a helper renders the odd frames (at most two ahead of
    // the sink); this thread renders the even ones and hands all frames to
    // the sink in order. Frames are rendered independently: same pixels.
    OddFrameWorker helper;
    if (parallel && r.outputFrames > 1)
      helper.start(r.outputFrames, [&](MeshRenderer& renderer, Eigen::MatrixX2d& V, int k) {
        return renderFrame(renderer, V, k);
      });
    MeshRenderer renderer;
    Eigen::MatrixX2d V;
    for (int k = 0; k < r.outputFrames; ++k) {
      cv::Mat frame = helper.running() && k % 2 == 1 ? helper.take(k) : renderFrame(renderer, V, k);
      sink(frame, k);
      progress("render", (k + 1) / static_cast<double>(r.outputFrames));
    }
  }
  r.totalMs = std::chrono::duration<double, std::milli>(Clock::now() - runStart).count();
  return r;
}

cv::Mat maskedTexture(const cv::Mat& sketchBgra, const cv::Mat& mask) {
  cv::Mat textureImage = sketchBgra.clone();
  cv::Mat soft, alpha;
  cv::GaussianBlur(mask, soft, cv::Size(3, 3), 0.8);
  cv::extractChannel(textureImage, alpha, 3);
  cv::min(alpha, soft, alpha);
  cv::insertChannel(alpha, textureImage, 3);
  return textureImage;
}

std::string pipelineReportJson(const PipelineResult& r) {
  using nlohmann::json;
  json timings = json::object();
  double total = 0;
  for (const auto& t : r.timings) {
    timings[t.stage] = t.ms;
    total += t.ms;
  }
  // Stages overlap when the pipeline runs on two threads: total is wall time.
  timings["total"] = r.totalMs > 0 ? r.totalMs : total;
  int flippedMax = 0;
  long flippedSum = 0;
  for (int f : r.flippedTriangles) {
    flippedMax = std::max(flippedMax, f);
    flippedSum += f;
  }
  json doc = {
      {"timings_ms", timings},
      {"frames", {{"video", r.tracks.frameCount()}, {"output", r.outputFrames}, {"fps", r.outputFps}}},
      {"sizes",
       {{"output", {r.outputWidth, r.outputHeight}},
        {"mesh_vertices", r.mesh.V.rows()},
        {"mesh_faces", r.mesh.F.rows()},
        {"sketch_boundary_points", r.sketchBoundary.rows()},
        {"video_boundary_points", r.videoBoundary.rows()},
        {"joints", r.sketchSkeleton.jointCount()},
        {"bones", r.sketchSkeleton.boneCount()}}},
      {"segmentation", {{"sketch", r.sketchMaskMethod}, {"frame", r.frameMaskMethod}}},
      {"root", r.root},
      {"quality",
       {{"flipped_triangles_max", flippedMax},
        {"flipped_triangles_mean", r.flippedTriangles.empty() ? 0.0 : double(flippedSum) / r.flippedTriangles.size()},
        {"flipped_triangles_per_frame", r.flippedTriangles},
        {"max_triangle_area_ratio", r.maxTriangleAreaRatio},
        {"mean_bone_angle_error_deg", r.meanBoneAngleErrorDeg},
        {"mesh_min_angle_deg", r.meshInfo.minAngleDeg}}},
      {"warnings", r.warnings},
  };
  return doc.dump(1) + "\n";
}

}  // namespace sketchanim
