// Synthetic ground truth: a procedurally drawn sketch, a driving video of a
// different drawing of the same kind (same skeleton topology, different
// proportions and textures) with known motion, and the truth for every stage
// (sketch skeleton, video skeleton, per-frame tracks with visibility, masks).
//
// Coordinates are pixels of the image a thing was drawn on: origin at the
// top-left pixel corner, x to the right, y down; points are (x, y).
//
// Characters are articulated parts (capsules, ellipses, polygons) attached to
// the bones of a skeleton and drawn back to front in a fixed per-part depth
// order. A joint is hidden in a frame when the front-most part covering the
// joint's position is not one of the parts the joint belongs to (the parts on
// the bones that meet at the joint); see SynthCase::tracks.
//
// Deterministic: the same options (seed included) give the same case, pixel
// for pixel, on the same machine. All randomness comes from std::mt19937_64
// seeded with the seed, through our own uniform/normal helpers.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sketchanim/core/skeleton.h"
#include "sketchanim/core/tracks.h"

namespace sketchanim {

enum class SynthKind { Biped, Quadruped, Inanimate };

/// Motions. Biped: Walk, Wave, Jump, Sway. Quadruped: Trot, Walk, Jump, Sway
/// (head nod and tail wag). Inanimate: Sway, Jump (hop, lamp-like).
enum class SynthMotion { Walk, Trot, Wave, Jump, Sway };

/// Camera paths (hand-held footage). The camera is a similarity per
/// frame, C_f: world (frame-0 image) pixels -> frame-f image pixels, identity
/// at frame 0. With t = f / fps seconds and k = min(width, height) / 256, the
/// image content moves by d = k (15 sin(2 pi t / 3) + 7.5 t, 6 sin(2 pi t / 2.1));
/// PanZoom also zooms by s = 1 + 0.1 sin(2 pi t / 4) and rolls by
/// 5 sin(2 pi t / 3.3) degrees about the image centre c:
/// C_f(p) = c + s R (p - c) + d.
enum class SynthCamera { None, Pan, PanZoom };

/// "biped", "quadruped", "inanimate"; parse throws std::invalid_argument.
std::string synthKindName(SynthKind kind);
SynthKind parseSynthKind(const std::string& name);
std::string synthMotionName(SynthMotion motion);
/// "none", "pan", "panzoom"; parse throws std::invalid_argument.
std::string synthCameraName(SynthCamera camera);
SynthCamera parseSynthCamera(const std::string& name);

/// What to generate. Every optional left empty is drawn from the seed.
struct SynthOptions {
  std::uint64_t seed = 1;
  SynthKind kind = SynthKind::Biped;
  std::optional<SynthMotion> motion;   ///< must suit the kind (see SynthMotion)
  std::optional<int> frames;           ///< video frames; default 24..120
  std::optional<int> videoWidth;       ///< default 256..720 (even)
  std::optional<int> videoHeight;      ///< default 256..720 (even)
  std::optional<double> fps;           ///< default 10..30
  std::optional<int> sketchSide;       ///< longest side of the sketch; default 320..800
  std::optional<bool> transparentSketch;  ///< default: 25% of seeds
  /// Background: 0 plain, 1 gradient, 2 noise texture, 3 cluttered shapes.
  std::optional<int> background;
  std::optional<double> noiseSigma;    ///< camera noise, grey levels; default 0..4
  std::optional<bool> motionBlur;      ///< sub-frame averaging; default 50% of seeds
  /// Inanimate variant: "lamp" (5-joint chain), "tree" (6-joint star),
  /// "plant" (5 joints); default drawn from the seed.
  std::optional<std::string> inanimateVariant;
  int supersample = 2;  ///< render at this factor and downsample (antialiasing)
  /// A moving camera re-shoots the scene (see SynthCamera); None keeps every
  /// case as it was, pixel for pixel. The background is drawn over the whole
  /// area the camera sees (real content where it reveals new area), the
  /// character is drawn in world coordinates through C_f (antialiased as
  /// ever), the truth positions are C_f(world position) (a joint may leave
  /// the image; its visibility stays that of the world scene: occlusion by
  /// the other parts only) and the coverage/labels are those of the frame.
  SynthCamera camera = SynthCamera::None;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
};

struct SynthScene;  // internal render state (rig, parts, textures, background)

/// A generated case. The video frames are rendered on demand by
/// renderSynthFrame so a writer can stream them.
struct SynthCase {
  SynthOptions options;      ///< as given
  SynthKind kind = SynthKind::Biped;
  std::string variant;       ///< "biped", "quadruped", "lamp", "tree", "plant"
  SynthMotion motion = SynthMotion::Walk;
  int width = 0, height = 0, frames = 0;  ///< video size and length
  double fps = 0;
  int background = 0;        ///< resolved background style (see SynthOptions)
  double noiseSigma = 0;     ///< resolved camera noise
  bool motionBlur = false;   ///< resolved
  SynthCamera camera = SynthCamera::None;  ///< as given
  /// The camera per frame (#frames entries, C_f as [A | t], x' = A x + t):
  /// world (frame-0 image) pixels -> frame-f pixels; identity for None.
  std::vector<Eigen::Matrix<double, 2, 3>> cameraPath;

  cv::Mat sketch;            ///< CV_8UC4 BGRA drawing (alpha 0 outside when transparent)
  bool sketchTransparent = false;
  cv::Mat sketchMask;        ///< CV_8UC1, 255 inside the drawn character, same size as sketch
  Skeleton sketchSkeleton;   ///< truth on the sketch (image size set)
  Skeleton videoSkeleton;    ///< the input on frame 0 (image size set)
  /// Truth for every frame. positions[0] equals videoSkeleton.joints exactly.
  /// visible[f][j] is false when a part drawn in front of the joint's own
  /// parts covers the joint's position in frame f.
  Tracks tracks;
  /// CV_8UC1, 255 inside the character's shape on frame 0 (covering at
  /// least half the pixel, at the frame's instant): the input of the stages
  /// after segmentation (mapping, tracking) when they are scored alone.
  cv::Mat frameMask;
  /// CV_8UC1, 255 where the character touches frame 0 as rendered: soft
  /// edges and, in a blurred frame, the smear over the shutter included (the
  /// convention of sketchMask and of cut-outs such as the real cases' frame
  /// masks). The truth for frame segmentation.
  cv::Mat frameCutout;
  /// The sketch skeleton driven by the true motion as the video shows it
  /// (camera motion included: from tracks.positions), per frame (#frames
  /// entries, each #J by 2, sketch pixels): every bone keeps its sketch
  /// length and turns by the same signed angle its video bone turned since
  /// frame 0; the root moves by the video root's displacement times the
  /// sketch/video size ratio (and scales with the video's global scale).
  std::vector<Eigen::MatrixX2d> sketchPoses;
  /// Bone-length-ratio difference between the sketch and video characters:
  /// max over bones of |(l_s/sum l_s) / (l_v/sum l_v) - 1| (>= 0.15 always).
  double boneRatioDifference = 0;
  std::vector<double> sketchBoneLengths;  ///< #B, in sketch pixels
  std::vector<double> videoBoneLengths;   ///< #B, in video pixels at frame 0

  std::shared_ptr<const SynthScene> scene;  ///< used by renderSynthFrame
};

/// The camera of a case at time `frame` (frames; fractional for the motion
/// blur's sub-frame times), world -> image. Identity for None.
Eigen::Matrix<double, 2, 3> synthCameraAt(const SynthCase& c, double frame);

/// Generates a case in memory (no I/O). Throws std::invalid_argument for
/// options that fail check() (sizes < 64 or > 2048, frames < 2, unknown
/// variant, ...) and for a motion unsuited to the kind.
SynthCase makeSynthCase(const SynthOptions& options);

/// Video frame f (0 <= f < c.frames) as CV_8UC4 BGRA, alpha 255, c.width by
/// c.height: background, character, motion blur and camera noise (the MP4
/// encoder adds the compression). Deterministic per (case, f); frames can be
/// rendered in any order. coverage (optional): the character's coverage as
/// rendered, CV_8UC1 0..255 (averaged over the shutter for a blurred frame).
cv::Mat renderSynthFrame(const SynthCase& c, int frame, cv::Mat* coverage = nullptr);

/// Frames 0, step, 2 step, ... of the case as CV_8UC3 BGR (what a video
/// decoder hands the pipeline), rendered by renderSynthFrame. step >= 1.
std::vector<cv::Mat> renderSynthFramesBgr(const SynthCase& c, int step = 1);

/// The character alone on frame f: CV_8UC1 coverage (0..255), and optionally
/// the front-most part label per pixel (CV_8UC1, 0 = none, else part index+1)
/// at the video resolution.
cv::Mat renderSynthCoverage(const SynthCase& c, int frame, cv::Mat* labels = nullptr);

/// Per video-character part (in drawing order, label - 1 of
/// renderSynthCoverage): the joints the part belongs to.
std::vector<std::vector<int>> synthPartOwners(const SynthCase& c);

/// Description of the case as JSON text (case.json): seed, kind, variant,
/// motion, sizes, resolved parameters, bone lengths, the ratio difference and
/// sketchPoses ("sketch_poses": per frame, per joint [x, y]).
std::string synthCaseJson(const SynthCase& c);

/// The bone-length-ratio difference used above (lengths #B each, > 0).
double boneLengthRatioDifference(const std::vector<double>& a, const std::vector<double>& b);

/// Draws a skeleton over an image (BGR or BGRA, returns BGR copy): bones as
/// lines, joints as filled discs; joints with visible[j] == false as hollow
/// red squares. visible may be empty (all visible).
cv::Mat drawSkeletonOverlay(const cv::Mat& image, const Eigen::MatrixX2d& joints,
                            const Eigen::MatrixX2i& bones, const std::vector<bool>& visible = {},
                            const cv::Scalar& colour = cv::Scalar(40, 200, 40));

}  // namespace sketchanim
