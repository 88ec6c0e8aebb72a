// The quality benchmark: runs the pipeline's stages on synthetic cases with
// known answers (and, with --real, on the real material in ../shared/data)
// and prints a markdown table; --json writes the numbers.
//
//   build/sketchanim_quality [--seeds 10] [--kinds biped,quadruped,inanimate]
//                            [--max-frames 48] [--json quality.json] [--real ../shared/data]
//                            [--first-seed 1] [--only-map [--map-pictures DIR] [--map-verbose]] [--only-track [--tracker fast|best] [--per-joint]
//                             [--no-cover-visibility] [--no-redetect]] [--camera none|pan|panzoom]
//
// --only-track scores the tracking stage alone (about 4x faster), with a
// line per case on stderr (and per joint with --per-joint). --real also runs
// the silhouette check per real case (silhouetteCheck below).
//
// Each stage is scored on its own, fed with the truth of the stages before it,
// so a number says how good that stage is (segmentation against the true
// masks; mapping from the true masks; tracking from the true frame-0 mask),
// and the animation is scored end to end (our whole pipeline against the
// sketch driven by the true motion).
#include <CLI/CLI.hpp>
#include <chrono>
#include <stdexcept>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "sketchanim/rig/bbw.h"
#include "sketchanim/geometry/contour.h"
#include "sketchanim/io/image_io.h"
#include "sketchanim/rig/lbs.h"
#include "sketchanim/mapping/mapping.h"
#include "sketchanim/rig/mesh.h"
#include "sketchanim/eval/metrics.h"
#include "sketchanim/rig/motion.h"
#include "sketchanim/pipeline/pipeline.h"
#include "sketchanim/segment/segment.h"
#include "sketchanim/eval/synth.h"
#include "sketchanim/tracking/track.h"
#include "sketchanim/tracking/track_loop.h"
#include "sketchanim/io/video_io.h"
#include "sketchanim/io/json_files.h"

using namespace sketchanim;
using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Silhouette of a mesh on a canvas `pad` pixels larger than the sketch on each side.
cv::Mat silhouette(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, cv::Size sketchSize, int pad) {
  cv::Mat m(sketchSize.height + 2 * pad, sketchSize.width + 2 * pad, CV_8UC1, cv::Scalar(0));
  const int shift = 4;
  for (int f = 0; f < F.rows(); ++f) {
    cv::Point pts[3];
    for (int k = 0; k < 3; ++k)
      pts[k] = cv::Point(static_cast<int>(std::lround((V(F(f, k), 0) + pad) * (1 << shift))),
                         static_cast<int>(std::lround((V(F(f, k), 1) + pad) * (1 << shift))));
    cv::fillConvexPoly(m, pts, 3, cv::Scalar(255), cv::LINE_8, shift);
  }
  return m;
}

// The sketch skinned by a sequence of skeleton poses (rest skeleton -> poses).
std::vector<Eigen::MatrixX2d> skin(const Mesh& mesh, const Eigen::MatrixXd& W, const Skeleton& rest,
                                   const std::vector<Eigen::MatrixX2d>& poses) {
  LbsDeformer lbs(mesh.V, W);
  TreeOrder order = bfsOrder(rest, chooseRoot(rest));
  std::vector<Eigen::MatrixX2d> out(poses.size());
  for (std::size_t k = 0; k < poses.size(); ++k)
    lbs.deform(boneTransforms(rest.joints, poses[k], rest.bones, order), out[k]);
  return out;
}

struct Accum {
  std::map<std::string, std::vector<double>> v;
  void add(const std::string& k, double x) { v[k].push_back(x); }
  double mean(const std::string& k) const {
    auto it = v.find(k);
    if (it == v.end() || it->second.empty()) return std::nan("");
    double s = 0;
    for (double x : it->second) s += x;
    return s / it->second.size();
  }
  double min(const std::string& k) const {
    auto it = v.find(k);
    if (it == v.end() || it->second.empty()) return std::nan("");
    return *std::min_element(it->second.begin(), it->second.end());
  }
  void merge(const Accum& o) {
    for (auto& [k, xs] : o.v) v[k].insert(v[k].end(), xs.begin(), xs.end());
  }
};

struct CaseScore {
  std::string kind;
  std::uint64_t seed;
  Accum a;
  std::string error;
  std::vector<std::string> groups;  ///< difficulties (see difficulties())
};

// The difficulties a case has, for the per-difficulty table: "occlusion"
// (at least 10% of its joint-frames after frame 0 truly hidden), "clutter"
// (the cluttered-shapes background), "blur" (motion blur), "long" (at least
// 72 frames scored; only with --max-frames 0 or >= 72), "easy" (none).
std::vector<std::string> difficulties(const SynthCase& c) {
  std::vector<std::string> g;
  double hidden = 0, n = 0;
  for (int f = 1; f < c.frames; ++f)
    for (bool v : c.tracks.visible[f]) hidden += !v, n += 1;
  if (n > 0 && hidden >= 0.1 * n) g.push_back("occlusion");
  if (c.background == 3) g.push_back("clutter");
  if (c.motionBlur) g.push_back("blur");
  if (c.frames >= 72) g.push_back("long");
  if (g.empty()) g.push_back("easy");
  return g;
}

// Tracking diagnostics (--only-track): --perturb N adds uniform noise of
// +-N grey levels (deterministic per case and frame) to the decoded frames,
// to check that a case's score does not hinge on tiny input changes;
// --dump DIR writes per frame and joint the error (px at 256 px scale) and
// visibility, tracked vs true, and an overlay PNG per frame (truth green,
// tracked magenta; hidden joints as hollow squares).
struct TrackDiag {
  int perturb = 0;
  std::string dumpDir;
};

CaseScore scoreCase(SynthKind kind, std::uint64_t seed, int maxFrames, const fs::path& tmp, bool onlyTrack,
                    bool perJoint, const TrackOptions& trackOpt, const TrackDiag& diag = {},
                    SynthCamera camera = SynthCamera::None) {
  CaseScore cs;
  cs.kind = synthKindName(kind);
  cs.seed = seed;
  Accum& a = cs.a;
  SynthOptions so;
  so.seed = seed;
  so.kind = kind;
  so.camera = camera;
  SynthCase probe = makeSynthCase(so);
  if (maxFrames > 0 && probe.frames > maxFrames) so.frames = maxFrames;
  SynthCase c = maxFrames > 0 && probe.frames > maxFrames ? makeSynthCase(so) : probe;
  cs.groups = difficulties(c);

  // Encode the video as a user would hand it to us (H.264), then decode it.
  fs::path video = tmp / ("case_" + cs.kind + "_" + std::to_string(seed) + ".mp4");
  {
    VideoWriteOptions wo;
    wo.fps = c.fps;
    wo.transparent = false;
    VideoWriter w(video.string(), c.width, c.height, wo);
    for (int f = 0; f < c.frames; ++f) w.write(renderSynthFrame(c, f));
    w.close();
  }
  std::vector<cv::Mat> frames;
  auto t0 = Clock::now();
  {
    VideoReader r(video.string());
    cv::Mat f;
    while (r.read(f)) frames.push_back(f.clone());
  }
  a.add("decode_ms_per_frame", msSince(t0) / std::max<std::size_t>(1, frames.size()));
  fs::remove(video);
  if (static_cast<int>(frames.size()) != c.frames) {
    cs.error = "decoded " + std::to_string(frames.size()) + " of " + std::to_string(c.frames) + " frames";
    return cs;
  }

  if (onlyTrack && diag.perturb > 0) {
    for (std::size_t f = 0; f < frames.size(); ++f) {
      cv::Mat noise(frames[f].size(), CV_16SC3);
      cv::RNG rng(seed * 1000003ULL + f * 7919ULL + 17);
      rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(-diag.perturb), cv::Scalar::all(diag.perturb + 1));
      cv::Mat f16;
      frames[f].convertTo(f16, CV_16SC3);
      f16 += noise;
      f16.convertTo(frames[f], CV_8UC3);
    }
  }
  if (onlyTrack) {
    // --dump keeps every step's diagnostics (the camera, the live points).
    std::vector<TrackStep> steps;
    OnTrackStep keep;
    if (!diag.dumpDir.empty()) keep = [&steps](int, const TrackStep& s) { steps.push_back(s); };
    t0 = Clock::now();
    Tracks tr = trackFrames(c.videoSkeleton, frames, c.frameMask, c.fps, trackOpt, keep);
    a.add("track_ms_per_frame", msSince(t0) / c.frames);
    TapVidMetrics tv = tapVidMetrics(c.tracks, tr);
    a.add("track_delta_avg", tv.positionAccuracy);
    a.add("track_oa", tv.occlusionAccuracy);
    a.add("track_aj", tv.averageJaccard);
    // Where the visibility errors are: truly visible flagged hidden, truly
    // hidden flagged visible (fractions of all joint-frames after frame 0).
    double fh = 0, fv = 0, n = 0;
    for (int f = 1; f < c.frames; ++f)
      for (int j = 0; j < tr.jointCount(); ++j) {
        n += 1;
        if (c.tracks.visible[f][j] && !tr.visible[f][j]) fh += 1;
        if (!c.tracks.visible[f][j] && tr.visible[f][j]) fv += 1;
      }
    if (perJoint) {
      // Per joint: frames truly visible flagged hidden / truly hidden flagged
      // visible / visible with error > 8 px at 256 px scale.
      const double k = 256.0 / std::max(c.width, c.height);
      for (int j = 0; j < tr.jointCount(); ++j) {
        int h = 0, v = 0, far = 0;
        for (int f = 1; f < c.frames; ++f) {
          h += c.tracks.visible[f][j] && !tr.visible[f][j];
          v += !c.tracks.visible[f][j] && tr.visible[f][j];
          far += c.tracks.visible[f][j] && k * (tr.positions[f].row(j) - c.tracks.positions[f].row(j)).norm() > 8;
        }
        std::fprintf(stderr, "    joint %-12s fh %2d fv %2d far %2d\n", c.tracks.joints[j].c_str(), h, v, far);
      }
    }
    if (!diag.dumpDir.empty()) {
      fs::path d = fs::path(diag.dumpDir) / (cs.kind + "_" + std::to_string(seed));
      fs::create_directories(d);
      {
        std::ofstream st(d / "steps.csv");
        // cam_err: the farthest the estimated camera puts an image corner
        // from where the true one does (px at 256 px scale).
        st << "frame,live,agreeing,redetected,cam_status,cam_err\n";
        const double k = 256.0 / std::max(c.width, c.height);
        for (int f = 1; f < c.frames; ++f) {
          const TrackStep& s = steps[f - 1];
          double camErr = 0;
          for (Eigen::Vector2d q : {Eigen::Vector2d(0, 0), Eigen::Vector2d(c.width, 0), Eigen::Vector2d(0, c.height),
                                    Eigen::Vector2d(c.width, c.height)}) {
            Eigen::Vector2d a = s.camera.leftCols<2>() * q + s.camera.col(2);
            Eigen::Vector2d b = c.cameraPath[f].leftCols<2>() * q + c.cameraPath[f].col(2);
            camErr = std::max(camErr, k * (a - b).norm());
          }
          st << f << "," << s.livePoints << "," << s.agreeingPoints << "," << int(s.redetected) << ","
             << int(s.cameraStatus) << "," << camErr << "\n";
        }
      }
      std::ofstream csv(d / "errors.csv");
      const double k = 256.0 / std::max(c.width, c.height);
      csv << "frame,joint,name,err256,true_vis,track_vis\n";
      for (int f = 0; f < c.frames; ++f) {
        for (int j = 0; j < tr.jointCount(); ++j)
          csv << f << "," << j << "," << c.tracks.joints[j] << ","
              << k * (tr.positions[f].row(j) - c.tracks.positions[f].row(j)).norm() << ","
              << int(c.tracks.visible[f][j]) << "," << int(tr.visible[f][j]) << "\n";
        cv::Mat o = drawSkeletonOverlay(frames[f], c.tracks.positions[f], c.videoSkeleton.bones, c.tracks.visible[f]);
        o = drawSkeletonOverlay(o, tr.positions[f], c.videoSkeleton.bones, tr.visible[f], cv::Scalar(255, 0, 255));
        char name[32];
        std::snprintf(name, sizeof name, "frame_%03d.png", f);
        writePng((d / name).string(), o);
      }
    }
    a.add("track_false_hidden", n > 0 ? fh / n : 0);
    a.add("track_false_visible", n > 0 ? fv / n : 0);
    std::fprintf(stderr, "  %s %s seed %d (%s, %.0f fps%s, %d frames): <d> %.3f OA %.3f AJ %.3f fh %.3f fv %.3f\n",
                 cs.kind.c_str(), c.variant.c_str(), int(seed), synthMotionName(c.motion).c_str(), c.fps,
                 c.motionBlur ? ", blur" : "", c.frames, tv.positionAccuracy, tv.occlusionAccuracy,
                 tv.averageJaccard, n > 0 ? fh / n : 0, n > 0 ? fv / n : 0);
    return cs;
  }

  // Segmentation.
  t0 = Clock::now();
  SegmentResult ss = segmentSketch(c.sketch, c.sketchTransparent);
  a.add("segment_sketch_ms", msSince(t0));
  a.add("iou_sketch", ss.status == SegmentStatus::Ok ? maskIoU(ss.mask, c.sketchMask) : 0.0);
  std::vector<cv::Mat> samples;
  for (int f = 0; f < c.frames; f += std::max(1, c.frames / 9)) samples.push_back(frames[f]);
  t0 = Clock::now();
  SegmentResult fsg = segmentFrame(frames[0], c.videoSkeleton, samples);
  a.add("segment_frame_ms", msSince(t0));
  a.add("iou_frame", fsg.status == SegmentStatus::Ok ? maskIoU(fsg.mask, c.frameCutout) : 0.0);

  // Mapping, from the true masks.
  Eigen::MatrixX2d bs = boundaryPolygon(c.sketchMask), bv = boundaryPolygon(c.frameMask);
  t0 = Clock::now();
  MappingResult m = mapSkeletonToSketch(c.videoSkeleton, bv, bs);
  a.add("map_ms", msSince(t0));
  if (m.status != MappingStatus::Failed) {
    JointError e = skeletonMappingError(c.sketchSkeleton.joints, m.mapped.joints, c.sketchMask);
    a.add("map_err_mean_pct", e.meanPercent);
    a.add("map_err_max_pct", e.maxPercent);
  }

  // Tracking, from the true frame-0 mask.
  t0 = Clock::now();
  Tracks tr = trackFrames(c.videoSkeleton, frames, c.frameMask, c.fps);
  a.add("track_ms_per_frame", msSince(t0) / c.frames);
  TapVidMetrics tv = tapVidMetrics(c.tracks, tr);
  a.add("track_delta_avg", tv.positionAccuracy);
  a.add("track_oa", tv.occlusionAccuracy);
  a.add("track_aj", tv.averageJaccard);

  // Animation, end to end: our pipeline vs the sketch driven by the true motion.
  PipelineInput in;
  in.sketch = c.sketch;
  in.sketchHasAlpha = c.sketchTransparent;
  in.videoSkeleton = c.videoSkeleton;
  MemoryFrameSource src(frames, c.fps);
  PipelineOptions po;
  t0 = Clock::now();
  PipelineResult r;
  try {
    r = animate(in, src, po, {}, {});
  } catch (const InputError& e) {
    cs.error = std::string("pipeline: ") + e.what();
    return cs;
  }
  a.add("pipeline_ms", msSince(t0));
  for (const auto& t : r.timings) a.add("stage_" + std::string(stageName(t.stage)) + "_ms", t.ms);
  std::vector<Eigen::MatrixX2d> ours = skin(r.mesh, r.weights, r.restSkeleton, r.sketchPoses);

  MeshResult tm = buildMesh(bs, c.sketchSkeleton);
  BbwResult tw = boundedBiharmonicWeights(tm.mesh.V, tm.mesh.F, c.sketchSkeleton.joints, c.sketchSkeleton.bones);
  // The truth under the paper's model: every frame, the true sketch skeleton's
  // bones point like the true video bones (Eq. 2 against that frame, sketch
  // lengths kept), with the root where the true motion puts it.
  TreeOrder order = bfsOrder(c.videoSkeleton, chooseRoot(c.videoSkeleton));
  std::vector<Eigen::MatrixX2d> truthPoses;
  for (int f = 0; f < c.frames; ++f) {
    Eigen::MatrixX2d P = matchPose(c.sketchSkeleton.joints, c.tracks.positions[f], c.videoSkeleton, order);
    Eigen::RowVector2d shift = c.sketchPoses[f].row(order.root) - P.row(order.root);
    P.rowwise() += shift;
    truthPoses.push_back(P);
  }
  std::vector<Eigen::MatrixX2d> truth = skin(tm.mesh, tw.W, c.sketchSkeleton, truthPoses);
  const int pad = std::max(c.sketch.cols, c.sketch.rows) / 2;
  double iouSum = 0, flipped = 0, p95 = 0;
  int n = std::min(ours.size(), truth.size());
  for (int k = 0; k < n; ++k) {
    iouSum += maskIoU(silhouette(ours[k], r.mesh.F, c.sketch.size(), pad), silhouette(truth[k], tm.mesh.F, c.sketch.size(), pad));
    flipped += flippedTriangles(r.mesh.V, ours[k], r.mesh.F);
    p95 = std::max(p95, areaDistortionPercentile(r.mesh.V, ours[k], r.mesh.F, 0.95));
  }
  a.add("anim_iou", n ? iouSum / n : 0);
  a.add("anim_flipped_per_frame", n ? flipped / n : 0);
  a.add("anim_flipped_pct", n ? 100.0 * flipped / n / std::max<long>(1, r.mesh.F.rows()) : 0);
  a.add("anim_area_p95", p95);
  a.add("anim_jitter", temporalJitter(ours));
  a.add("anim_bone_angle_deg", r.meanBoneAngleErrorDeg);
  return cs;
}

std::string fmt(double v, int prec = 3) {
  if (std::isnan(v)) return "missing";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

// --only-map: the mapping stage alone (from the true masks), a line per case
// on stderr with its worst joint, and per kind a per-joint table of the mean
// and max error (% of the sketch mask's box diagonal).
struct JointStats {
  std::vector<std::string> names;
  std::vector<std::vector<double>> err;  // per joint, per case
};

// Picture for --map-pictures: the frame mask with the video skeleton (left),
// the sketch mask with the true (green) and mapped (red) skeletons and the
// matched boundary's points (blue) (right).
void drawSkeleton(cv::Mat& img, const Eigen::MatrixX2d& J, const Eigen::MatrixX2i& bones, cv::Scalar col, double k) {
  for (int b = 0; b < bones.rows(); ++b)
    cv::line(img, cv::Point2d(J(bones(b, 0), 0) * k, J(bones(b, 0), 1) * k), cv::Point2d(J(bones(b, 1), 0) * k, J(bones(b, 1), 1) * k), col, 1,
             cv::LINE_AA);
  for (int j = 0; j < J.rows(); ++j) cv::circle(img, cv::Point2d(J(j, 0) * k, J(j, 1) * k), 3, col, -1, cv::LINE_AA);
}

void mapPicture(const fs::path& file, const cv::Mat& frameMask, const Skeleton& kv, const cv::Mat& sketchMask, const Skeleton& truth,
                const MappingResult& m, const Eigen::MatrixX2d& bv) {
  const int H = 400;
  const double kv_ = double(H) / frameMask.rows, ks = double(H) / sketchMask.rows;
  cv::Mat a, b;
  cv::cvtColor(frameMask / 2 + 100, a, cv::COLOR_GRAY2BGR);
  cv::cvtColor(sketchMask / 2 + 100, b, cv::COLOR_GRAY2BGR);
  cv::resize(a, a, cv::Size(), kv_, kv_);
  cv::resize(b, b, cv::Size(), ks, ks);
  drawSkeleton(a, kv.joints, kv.bones, cv::Scalar(0, 0, 255), kv_);
  for (int i = 0; i < m.match.matched.rows(); i += 4) {
    const double h = double(i) / m.match.matched.rows() * 180;
    cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(h, 255, 255)), bgr;
    cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
    const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
    cv::circle(b, cv::Point2d(m.match.matched(i, 0) * ks, m.match.matched(i, 1) * ks), 2, cv::Scalar(c[0], c[1], c[2]), -1);
    cv::circle(a, cv::Point2d(bv(i, 0) * kv_, bv(i, 1) * kv_), 2, cv::Scalar(c[0], c[1], c[2]), -1);
  }
  for (std::size_t q = 0; q < m.protrusions.size(); ++q) {
    const Protrusion& pr = m.protrusions[q];
    for (std::size_t k = 0; k + 1 < pr.path.size(); ++k)
      cv::line(b, cv::Point2d(pr.path[k].x() * ks, pr.path[k].y() * ks), cv::Point2d(pr.path[k + 1].x() * ks, pr.path[k + 1].y() * ks),
               int(k) < pr.limbEnd ? cv::Scalar(0, 200, 255) : cv::Scalar(200, 200, 0), 1);
    cv::circle(b, cv::Point2d(pr.leaf.x() * ks, pr.leaf.y() * ks), 6, cv::Scalar(0, 200, 255), 1);
  }
  for (std::size_t j = 0; j < m.leafProtrusion.size(); ++j)
    if (m.leafProtrusion[j] >= 0)
      cv::putText(b, std::to_string(m.leafProtrusion[j]), cv::Point2d(m.mapped.joints(j, 0) * ks + 4, m.mapped.joints(j, 1) * ks),
                  cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0));
  for (std::size_t q = 0; q < m.protrusions.size(); ++q)
    cv::putText(b, std::to_string(q), cv::Point2d(m.protrusions[q].leaf.x() * ks - 12, m.protrusions[q].leaf.y() * ks),
                cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(120, 0, 120));
  drawSkeleton(b, truth.joints, truth.bones, cv::Scalar(0, 160, 0), ks);
  for (int j = 0; j < truth.jointCount() && j < static_cast<int>(kv.names.size()); ++j) {
    const std::string& nm = kv.names[j];
    const std::size_t u = nm.find('_');
    const std::string tag = u != std::string::npos && u + 1 < nm.size() ? nm.substr(0, 1) + nm.substr(u + 1, 1) : nm.substr(0, 2);
    cv::putText(b, tag, cv::Point2d(truth.joints(j, 0) * ks - 14, truth.joints(j, 1) * ks + 10), cv::FONT_HERSHEY_PLAIN, 0.8,
                cv::Scalar(0, 100, 0));
    cv::putText(a, tag, cv::Point2d(kv.joints(j, 0) * kv_ - 14, kv.joints(j, 1) * kv_ + 10), cv::FONT_HERSHEY_PLAIN, 0.8,
                cv::Scalar(0, 0, 120));
  }
  drawSkeleton(b, m.mapped.joints, m.mapped.bones, cv::Scalar(0, 0, 255), ks);
  cv::Mat out;
  cv::hconcat(a, b, out);
  cv::imwrite(file.string(), out);
}

void mapOnly(SynthKind kind, int firstSeed, int seeds, int maxFrames, Accum& a, std::map<std::string, JointStats>& perJoint, json& out,
             const std::string& pictures, bool verbose) {
  for (int s = firstSeed; s < firstSeed + seeds; ++s) {
    SynthOptions so;
    so.seed = static_cast<std::uint64_t>(s);
    so.kind = kind;
    // As scoreCase makes it (the frame count changes the generated case).
    SynthCase c = makeSynthCase(so);
    if (maxFrames > 0 && c.frames > maxFrames) {
      so.frames = maxFrames;
      c = makeSynthCase(so);
    }
    Eigen::MatrixX2d bs = boundaryPolygon(c.sketchMask), bv = boundaryPolygon(c.frameMask);
    auto t0 = Clock::now();
    MappingResult m = mapSkeletonToSketch(c.videoSkeleton, bv, bs);
    const double ms = msSince(t0);
    a.add("map_ms", ms);
    if (m.status == MappingStatus::Failed) {
      std::fprintf(stderr, "  %s seed %d: mapping failed: %s\n", c.variant.c_str(), s, m.message.c_str());
      continue;
    }
    JointError e = skeletonMappingError(c.sketchSkeleton.joints, m.mapped.joints, c.sketchMask);
    a.add("map_err_mean_pct", e.meanPercent);
    a.add("map_err_max_pct", e.maxPercent);
    if (!pictures.empty()) {
      // the video boundary's points in the same colours as their matches
      fs::create_directories(pictures);
      mapPicture(fs::path(pictures) / (synthKindName(kind) + "_" + std::to_string(s) + ".png"), c.frameMask, c.videoSkeleton,
                 c.sketchMask, c.sketchSkeleton, m, bv);
    }
    if (verbose) {
      for (std::size_t q = 0; q < m.protrusions.size(); ++q)
        std::fprintf(stderr, "    protrusion %zu leaf (%.0f %.0f) hw %.1f body %.1f section %.1f prom %.1f\n", q, m.protrusions[q].leaf.x(),
                     m.protrusions[q].leaf.y(), m.protrusions[q].halfWidth, m.protrusions[q].bodyHalfWidth,
                     m.protrusions[q].sectionHalfWidth, m.protrusions[q].prominence);
      for (std::size_t j = 0; j < m.leafProtrusion.size(); ++j)
        if (m.leafProtrusion[j] >= 0) std::fprintf(stderr, "    leaf %s -> %d\n", c.videoSkeleton.names[j].c_str(), m.leafProtrusion[j]);
    }
    const double diag = maskBoxDiagonal(c.sketchMask);
    JointStats& js = perJoint[c.variant];
    const int J = c.sketchSkeleton.jointCount();
    if (js.names.empty()) {
      js.names = c.videoSkeleton.names;
      js.err.assign(J, {});
    }
    int worst = 0;
    double wv = -1;
    for (int j = 0; j < J && j < static_cast<int>(js.err.size()); ++j) {
      const double v = 100.0 * (c.sketchSkeleton.joints.row(j) - m.mapped.joints.row(j)).norm() / diag;
      js.err[j].push_back(v);
      if (v > wv) wv = v, worst = j;
    }
    out["cases"].push_back({{"kind", synthKindName(kind)}, {"seed", s}, {"map_err_mean_pct", e.meanPercent},
                            {"map_err_max_pct", e.maxPercent}, {"map_ms", ms}});
    std::fprintf(stderr, "  %s %s seed %d: mean %.2f max %.2f (worst %s) %.1f ms\n", synthKindName(kind).c_str(),
                 c.variant.c_str(), s, e.meanPercent, e.maxPercent,
                 worst < static_cast<int>(js.names.size()) ? js.names[worst].c_str() : "?", ms);
  }
}

void printJointStats(const std::map<std::string, JointStats>& perJoint) {
  for (const auto& [variant, js] : perJoint) {
    std::printf("\n%s per joint (mean / max %%, n cases):", variant.c_str());
    for (std::size_t j = 0; j < js.err.size(); ++j) {
      if (js.err[j].empty()) continue;
      double sum = 0, mx = 0;
      for (double v : js.err[j]) sum += v, mx = std::max(mx, v);
      std::printf(" %s %.2f/%.1f;", j < js.names.size() ? js.names[j].c_str() : "?", sum / js.err[j].size(), mx);
    }
    std::printf("\n");
  }
}

// A real case is scored where it has a full sketch skeleton as truth; a case
// with other truth (ad-char1: named joints only) is skipped with a line.
bool hasSketchSkeletonTruth(const fs::path& d) {
  if (fs::exists(d / "sketch_skeleton.json")) return true;
  std::fprintf(stderr, "%s: no sketch_skeleton.json, skipped\n", d.filename().string().c_str());
  return false;
}

void realMapOnly(const fs::path& root, const std::string& pictures = "") {
  std::printf("\n| real case | mapping error mean / max %% | ms |\n|---|---|---|\n");
  std::vector<fs::path> dirs;
  for (auto& e : fs::directory_iterator(root / "cases"))
    if (e.is_directory()) dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  for (const fs::path& d : dirs) {
    if (!hasSketchSkeletonTruth(d)) continue;
    Skeleton kv = readSkeleton((d / "video_skeleton.json").string());
    Skeleton ks = readSkeleton((d / "sketch_skeleton.json").string());
    cv::Mat sketchMask = loadMask((d / "sketch_mask.png").string());
    cv::Mat fm;
    std::string from = "true masks";
    if (fs::exists(d / "frame_mask.png")) {
      fm = loadMask((d / "frame_mask.png").string());
    } else {  // no true frame mask: segmented as the pipeline does, from ~9 sampled frames
      fs::path videoPath = fs::exists(d / "video.mp4") ? d / "video.mp4" : d / "video.gif";
      std::vector<cv::Mat> samples;
      VideoReader reader(videoPath.string());
      const int step = std::max(1, reader.info().frameCount / 9);
      cv::Mat f, first;
      for (int i = 0; reader.read(f) && samples.size() < 9; ++i) {
        if (i == 0) first = f.clone();
        if (i % step == 0) samples.push_back(f.clone());
      }
      SegmentResult sr = segmentFrame(first, kv, samples);
      if (sr.status != SegmentStatus::Ok) continue;
      fm = sr.mask;
      from = "segmented frame";
    }
    auto t0 = Clock::now();
    MappingResult m = mapSkeletonToSketch(kv, boundaryPolygon(fm), boundaryPolygon(sketchMask));
    const double ms = msSince(t0);
    if (m.status == MappingStatus::Failed) continue;
    JointError je = skeletonMappingError(ks.joints, m.mapped.joints, sketchMask);
    const double diag = maskBoxDiagonal(sketchMask);
    if (!pictures.empty()) {
      fs::create_directories(pictures);
      mapPicture(fs::path(pictures) / ("real_" + d.filename().string() + ".png"), fm, kv, sketchMask, ks, m, boundaryPolygon(fm));
    }
    std::printf("| %s (%s) | %s / %s | %.1f |\n", d.filename().c_str(), from.c_str(), fmt(je.meanPercent, 2).c_str(),
                fmt(je.maxPercent, 2).c_str(), ms);
    std::fprintf(stderr, "  %s per joint:", d.filename().c_str());
    for (int j = 0; j < ks.jointCount(); ++j)
      std::fprintf(stderr, " %s %.1f;", j < static_cast<int>(kv.names.size()) ? kv.names[j].c_str() : "?",
                   100.0 * (ks.joints.row(j) - m.mapped.joints.row(j)).norm() / diag);
    std::fprintf(stderr, "\n");
  }
}

// Issue item 4, the silhouette check: the frame-0 mask, meshed and skinned
// (BBW + LBS, as the pipeline does for the sketch) by the tracked skeleton,
// against a segmentation of each frame (segmentFrame seeded by the tracked
// skeleton, with the video's background samples); IoU per frame. Frames the
// segmentation refuses are skipped. Also the IoU of the unmoved frame-0 mask
// (the floor: what no tracking gives).
void silhouetteCheck(const std::string& name, const fs::path& videoPath, const Skeleton& kv, const cv::Mat& mask0In,
                     json& out) {
  std::vector<cv::Mat> frames;
  double fps = 25;
  {
    VideoReader r(videoPath.string());
    fps = r.info().fps > 0 ? r.info().fps : 25;
    cv::Mat f;
    while (r.read(f)) frames.push_back(f.clone());
  }
  if (frames.size() < 2) return;
  std::vector<cv::Mat> samples;
  const int sstep = std::max<int>(1, int(frames.size()) / 9);
  for (std::size_t i = 0; i < frames.size() && samples.size() < 9; i += sstep) samples.push_back(frames[i]);
  cv::Mat mask0 = mask0In;
  if (mask0.empty()) {
    SegmentResult s = segmentFrame(frames[0], kv, samples);
    if (s.status != SegmentStatus::Ok) return;
    mask0 = s.mask;
  }
  Tracks tr = trackFrames(kv, frames, mask0, fps);
  ContourResult c = traceBoundary(mask0);
  if (c.status != ContourStatus::Ok) return;
  MeshResult mr = buildMesh(c.polygon, kv);
  BbwResult w = boundedBiharmonicWeights(mr.mesh.V, mr.mesh.F, kv.joints, kv.bones);
  LbsDeformer lbs(mr.mesh.V, w.W);
  TreeOrder order = bfsOrder(kv, chooseRoot(kv));
  const cv::Size size = frames[0].size();
  // Up to 24 frames, evenly spread (segmentation is the slow part).
  const int F = int(frames.size()), step = std::max(1, (F - 1) / 24);
  double sum = 0, mn = 1, sum0 = 0;
  int n = 0, refused = 0;
  std::string methods;
  for (int f = step; f < F; f += step) {
    Skeleton sk = kv;
    for (int j = 0; j < sk.jointCount(); ++j) {
      sk.joints(j, 0) = std::clamp(tr.positions[f](j, 0), 0.0, size.width - 1.0);
      sk.joints(j, 1) = std::clamp(tr.positions[f](j, 1), 0.0, size.height - 1.0);
    }
    SegmentResult s = segmentFrame(frames[f], sk, samples);
    if (s.status != SegmentStatus::Ok) {
      ++refused;
      continue;
    }
    if (methods.find(s.method) == std::string::npos) methods += (methods.empty() ? "" : ",") + s.method;
    Eigen::MatrixX2d V;
    lbs.deform(boneTransforms(kv.joints, tr.positions[f], kv.bones, order), V);
    cv::Mat warped = silhouette(V, mr.mesh.F, size, 0);
    double iou = maskIoU(warped, s.mask);
    sum += iou;
    mn = std::min(mn, iou);
    sum0 += maskIoU(mask0, s.mask);
    ++n;
  }
  if (n == 0) {
    std::printf("| %s | silhouette IoU | no frame segmented (%d refused) |\n", name.c_str(), refused);
    return;
  }
  out["real"]["silhouette_iou_mean"][name] = sum / n;
  out["real"]["silhouette_iou_min"][name] = mn;
  out["real"]["silhouette_iou_frozen_mean"][name] = sum0 / n;
  std::printf("| %s | silhouette IoU mean / min, %d of %d frames (%s; %d refused); unmoved frame-0 mask | %s / %s; %s |\n",
              name.c_str(), n, n + refused, methods.c_str(), refused, fmt(sum / n).c_str(), fmt(mn).c_str(),
              fmt(sum0 / n).c_str());
}

void realData(const fs::path& root, json& out) {
  std::printf("\n### Real material (%s)\n\n| item | measure | value |\n|---|---|---|\n", root.c_str());
  Accum a;
  for (auto& e : fs::directory_iterator(root / "sketches")) {
    std::string name = e.path().filename().string();
    if (name.find("_mask") != std::string::npos || e.path().extension() != ".png") continue;
    LoadedImage img = loadImage(e.path().string());
    cv::Mat truth = loadMask((root / "sketches" / (e.path().stem().string() + "_mask.png")).string());
    SegmentResult s = segmentSketch(img.bgra, img.hasAlpha);
    double iou = s.status == SegmentStatus::Ok ? maskIoU(s.mask, truth) : 0;
    a.add("real_iou_sketch", iou);
    out["real"]["sketch_iou"][name] = iou;
    std::printf("| %s | sketch IoU | %s |\n", name.c_str(), fmt(iou).c_str());
  }
  for (auto& e : fs::directory_iterator(root / "cases")) {
    if (!e.is_directory()) continue;
    fs::path d = e.path();
    std::string name = d.filename().string();
    if (!hasSketchSkeletonTruth(d)) continue;
    Skeleton kv = readSkeleton((d / "video_skeleton.json").string());
    Skeleton ks = readSkeleton((d / "sketch_skeleton.json").string());
    cv::Mat sketchMask = loadMask((d / "sketch_mask.png").string());
    fs::path videoPath = fs::exists(d / "video.mp4") ? d / "video.mp4" : d / "video.gif";
    cv::Mat frame0 = readFirstFrame(videoPath.string());
    silhouetteCheck(name, videoPath, kv,
                    fs::exists(d / "frame_mask.png") ? loadMask((d / "frame_mask.png").string()) : cv::Mat(), out);
    if (fs::exists(d / "frame_mask.png")) {
      cv::Mat fm = loadMask((d / "frame_mask.png").string());
      // As the pipeline runs it: with about 9 frames sampled from the video
      // for the still-camera background model; and from the first frame alone.
      std::vector<cv::Mat> samples;
      {
        VideoReader reader(videoPath.string());
        const int step = std::max(1, reader.info().frameCount / 9);
        cv::Mat f;
        for (int i = 0; reader.read(f) && samples.size() < 9; ++i)
          if (i % step == 0) samples.push_back(f.clone());
      }
      SegmentResult s = segmentFrame(frame0, kv, samples);
      double iou = s.status == SegmentStatus::Ok ? maskIoU(s.mask, fm) : 0;
      out["real"]["frame_iou"][name] = iou;
      std::printf("| %s | frame IoU (%s) | %s |\n", name.c_str(), s.method.c_str(), fmt(iou).c_str());
      SegmentResult alone = segmentFrame(frame0, kv);
      double ioua = alone.status == SegmentStatus::Ok ? maskIoU(alone.mask, fm) : 0;
      out["real"]["frame_iou_first_frame_only"][name] = ioua;
      std::printf("| %s | frame IoU, first frame alone (%s) | %s |\n", name.c_str(), alone.method.c_str(),
                  fmt(ioua).c_str());
      MappingResult m = mapSkeletonToSketch(kv, boundaryPolygon(fm), boundaryPolygon(sketchMask));
      if (m.status != MappingStatus::Failed) {
        JointError je = skeletonMappingError(ks.joints, m.mapped.joints, sketchMask);
        out["real"]["map_err_mean_pct"][name] = je.meanPercent;
        std::printf("| %s | mapping error mean / max %% (true masks) | %s / %s |\n", name.c_str(),
                    fmt(je.meanPercent, 2).c_str(), fmt(je.maxPercent, 2).c_str());
      }
    }
  }
  std::printf("| sketches | mean / min IoU | %s / %s |\n", fmt(a.mean("real_iou_sketch")).c_str(),
              fmt(a.min("real_iou_sketch")).c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"SketchAnim quality benchmark"};
  int seeds = 10, maxFrames = 48;
  std::string kinds = "biped,quadruped,inanimate", jsonPath, real;
  app.add_option("--seeds", seeds, "Cases per kind (seeds 1..N)");
  app.add_option("--kinds", kinds, "Comma-separated kinds");
  app.add_option("--max-frames", maxFrames, "Cap on frames per case (0: as generated)");
  app.add_option("--json", jsonPath, "Write the numbers as JSON");
  app.add_option("--real", real, "Also score the real material in this folder (../shared/data)");
  int firstSeed = 1;
  bool onlyTrack = false, perJoint = false;
  std::string tracker = "best";
  app.add_option("--first-seed", firstSeed, "First seed (cases use seeds first..first+N-1)");
  bool onlyMap = false;
  std::string mapPictures;
  bool mapVerbose = false;
  app.add_flag("--map-verbose", mapVerbose, "With --only-map: the protrusions and the leaves' assignment per case on stderr");
  app.add_option("--map-pictures", mapPictures, "With --only-map: write a picture per case (and per --real case) into this folder");
  app.add_flag("--only-map", onlyMap, "Score the mapping stage only (seconds; per-case lines on stderr, per-joint table; --real: mapping only)");
  app.add_flag("--only-track", onlyTrack, "Score the tracking stage only (faster; per-case lines on stderr)");
  app.add_flag("--per-joint", perJoint, "With --only-track: per-joint visibility and distance errors on stderr");
  // Diagnostic switches of the tracker (--only-track), applied to the preset.
  TrackOptions::Visibility visibility = TrackOptions::best().visibility;
  bool noCover = false, noRedetect = false;
  app.add_flag("--no-cover-visibility", noCover, "With --only-track: visibility by the live fraction only");
  app.add_flag("--no-redetect", noRedetect, "With --only-track: no whole-skeleton re-detection");
  app.add_option("--tracker", tracker, "Tracker preset for --only-track: fast or best");
  TrackDiag diag;
  app.add_option("--perturb", diag.perturb, "With --only-track: add uniform noise of +-N grey levels to the decoded frames");
  app.add_option("--dump", diag.dumpDir, "With --only-track: per-case folder of per-frame joint errors (CSV) and overlays");
  bool noBoneSearch = false;
  app.add_flag("--no-bone-search", noBoneSearch, "With --only-track: no articulated bone search");
  bool noShiftVerify = false;
  app.add_flag("--no-shift-verify", noShiftVerify, "With --only-track: TrackOptions::Search::coarseShiftVerify off");
  std::string camera = "none";
  app.add_option("--camera", camera,
                 "Every case re-shot by a moving camera: none, pan, panzoom (SynthOptions::camera; frame "
                 "segmentation, tracking and animation are all scored under it)");
  bool noCameraMotion = false;
  app.add_flag("--no-camera-motion", noCameraMotion, "With --only-track: TrackOptions::Camera::enabled off (no camera compensation)");
  bool noRegion = false, anySibling = false, noLostLook = false;
  app.add_option("--region-whole-bone", visibility.regionWholeBoneRatio, "With --only-track: TrackOptions::Visibility::regionWholeBoneRatio (0: off)");
  app.add_option("--region-max-reach", visibility.regionMaxReach, "With --only-track: TrackOptions::Visibility::regionMaxReach (0: off)");
  app.add_flag("--no-lost-appearance", noLostLook, "With --only-track: TrackOptions::Visibility::lostAppearanceCheck off");
  app.add_option("--lost-agree-grey", visibility.lostAgreeGrey, "With --only-track: TrackOptions::Visibility::lostAgreeGrey");
  app.add_option("--lost-agree-fraction", visibility.lostAgreeFraction, "With --only-track: TrackOptions::Visibility::lostAgreeFraction");
  app.add_flag("--any-sibling-region", anySibling,
               "With --only-track: TrackOptions::Visibility::regionSiblingLongestOnly off (every sibling region keeps the short bones)");
  app.add_flag("--no-region-visibility", noRegion,
               "With --only-track: TrackOptions::Visibility::byRegion off (each point shows its nearest bone)");
  CLI11_PARSE(app, argc, argv);
  TrackOptions trackOpt = TrackOptions::preset(trackerModeFromString(tracker));
  trackOpt.visibility = visibility;
  trackOpt.visibility.byCover = !noCover;
  trackOpt.visibility.byRegion = !noRegion;
  trackOpt.visibility.regionSiblingLongestOnly = !anySibling;
  trackOpt.visibility.lostAppearanceCheck = !noLostLook;
  if (noRedetect) trackOpt.redetect.enabled = false;
  trackOpt.search.boneSearch = !noBoneSearch;
  trackOpt.search.coarseShiftVerify = !noShiftVerify;
  trackOpt.camera.enabled = !noCameraMotion;
  try {
    trackOpt.check();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }

  fs::path tmp = fs::temp_directory_path() / ("sketchanim_quality_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  std::vector<SynthKind> kindList;
  std::stringstream ks(kinds);
  for (std::string k; std::getline(ks, k, ',');) kindList.push_back(parseSynthKind(k));

  const std::vector<std::pair<std::string, std::string>> columns = {
      {"iou_sketch", "seg IoU sketch"},      {"iou_frame", "seg IoU frame"},
      {"map_err_mean_pct", "map err mean %"}, {"map_err_max_pct", "map err max %"},
      {"track_delta_avg", "track <δ>avg"},    {"track_oa", "track OA"},
      {"track_aj", "track AJ"},               {"track_false_hidden", "false hidden"},
      {"track_false_visible", "false visible"}, {"anim_iou", "anim IoU"},
      {"anim_bone_angle_deg", "bone angle °"}, {"anim_flipped_pct", "flipped tri %"},
      {"anim_area_p95", "area p95"},          {"anim_jitter", "jitter px"},
      {"track_ms_per_frame", "track ms/frame"}, {"decode_ms_per_frame", "decode ms/frame"},
      {"pipeline_ms", "pipeline ms"}};
  json out;
  if (onlyMap) {
    Accum all;
    std::map<std::string, JointStats> pj;
    std::printf("| kind | map err mean %% | map err max %% | map ms |\n|---|---|---|---|\n");
    for (SynthKind kind : kindList) {
      Accum a;
      mapOnly(kind, firstSeed, seeds, maxFrames, a, pj, out, mapPictures, mapVerbose);
      std::printf("| %s | %s | %s | %s |\n", synthKindName(kind).c_str(), fmt(a.mean("map_err_mean_pct"), 2).c_str(),
                  fmt(a.mean("map_err_max_pct"), 2).c_str(), fmt(a.mean("map_ms"), 1).c_str());
      all.merge(a);
    }
    printJointStats(pj);
    if (!real.empty()) realMapOnly(real, mapPictures);
    fs::remove_all(tmp);
    if (!jsonPath.empty()) {
      std::ofstream f(jsonPath);
      f << out.dump(1) << "\n";
    }
    return 0;
  }
  Accum overall;
  auto start = Clock::now();
  std::map<std::string, Accum> perKind, perDifficulty;
  for (SynthKind kind : kindList) {
    for (int s = firstSeed; s < firstSeed + seeds; ++s) {
      CaseScore cs = scoreCase(kind, static_cast<std::uint64_t>(s), maxFrames, tmp, onlyTrack, perJoint, trackOpt, diag,
                               parseSynthCamera(camera));
      std::fprintf(stderr, "%s seed %d: %s (%.0f s)\n", cs.kind.c_str(), s, cs.error.empty() ? "ok" : cs.error.c_str(),
                   msSince(start) / 1000);
      json cj = {{"kind", cs.kind}, {"seed", s}};
      for (auto& [k, xs] : cs.a.v) cj[k] = xs.empty() ? 0.0 : xs[0];
      if (!cs.error.empty()) cj["error"] = cs.error;
      out["cases"].push_back(cj);
      perKind[cs.kind].merge(cs.a);
      for (const std::string& g : cs.groups) perDifficulty[g].merge(cs.a);
      overall.merge(cs.a);
    }
  }
  std::printf("| kind |");
  for (auto& c : columns) std::printf(" %s |", c.second.c_str());
  std::printf("\n|---|");
  for (std::size_t i = 0; i < columns.size(); ++i) std::printf("---|");
  std::printf("\n");
  auto row = [&](const std::string& name, const Accum& a) {
    std::printf("| %s |", name.c_str());
    for (auto& c : columns) {
      double v = a.mean(c.first);
      std::printf(" %s |", fmt(v, c.first.find("ms") != std::string::npos ? 1 : 3).c_str());
      out["summary"][name][c.first] = std::isnan(v) ? json(nullptr) : json(v);
    }
    std::printf("\n");
  };
  for (auto& [k, a] : perKind) row(k, a);
  row("overall", overall);
  // Tracking per difficulty (a case counts in each of its difficulties).
  std::printf("\n| difficulty | cases | track <δ>avg | track OA | track AJ |\n|---|---|---|---|---|\n");
  for (auto& [g, a] : perDifficulty) {
    const auto it = a.v.find("track_oa");
    std::printf("| %s | %zu | %s | %s | %s |\n", g.c_str(), it == a.v.end() ? std::size_t(0) : it->second.size(),
                fmt(a.mean("track_delta_avg"), 3).c_str(), fmt(a.mean("track_oa"), 3).c_str(),
                fmt(a.mean("track_aj"), 3).c_str());
    for (const char* k : {"track_delta_avg", "track_oa", "track_aj"}) {
      double v = a.mean(k);
      out["difficulty"][g][k] = std::isnan(v) ? json(nullptr) : json(v);
    }
  }
  std::printf("\nStage timings (mean ms per case):");
  for (auto& [k, xs] : overall.v)
    if (k.rfind("stage_", 0) == 0) std::printf(" %s %.1f;", k.substr(6, k.size() - 9).c_str(), overall.mean(k));
  std::printf("\nwall time %.1f s for %zu cases\n", msSince(start) / 1000, out["cases"].size());
  if (!real.empty()) realData(real, out);
  fs::remove_all(tmp);
  if (!jsonPath.empty()) {
    std::ofstream f(jsonPath);
    f << out.dump(1) << "\n";
  }
  return 0;
}
