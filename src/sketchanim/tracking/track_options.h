// The tracker's options (stage 6) and its two presets, fast and best.
//
// Only what a command, a test, a benchmark or a user tunes is an option; the
// tracker's other figures are named constants beside the code that uses
// them. Lengths are pixels: input pixels (of the video frame) where so
// noted, else work pixels (the frame downscaled to workMaxSide).
#pragma once
#include <string>

#include "sketchanim/vision/camera_motion.h"

namespace sketchanim {

enum class TrackerMode {
  Fast,  ///< pyramidal Lucas-Kanade on the points; faster than real time
  Best,  ///< DIS dense flow + re-matching against frame 0 every frame; most accurate
};

/// "fast" / "best" (the CLI's --tracker). Throws InputError for anything else.
TrackerMode trackerModeFromString(const std::string& name);
const char* trackerModeName(TrackerMode mode);

/// The defaults are the best preset; TrackOptions::fast() is the other one.
struct TrackOptions {
  /// The flow that moves the points from frame to frame: Fast, pyramidal
  /// Lucas-Kanade on the points; Best, DIS dense flow over the character.
  TrackerMode mode = TrackerMode::Best;
  /// Frames are tracked at most this large (longest side, pixels), for speed;
  /// larger videos are downscaled and the results scaled back. 0 = never.
  int workMaxSide = 640;

  struct Points {
    /// About this many points are sampled on the character in frame 0: more
    /// points steady the joints' fits, and cost flow.
    int maxPoints = 2000;
    /// Without a mask the points lie within this distance of a bone (input
    /// pixels); 0 = 0.3 x the median bone length, at least 4 px.
    double bandRadius = 0;
    /// A joint is placed from the points within this distance of it (input
    /// pixels); 0 = 0.45 x its shortest bone, within [6 px, 0.05 x the
    /// frame's diagonal].
    double neighbourhoodRadius = 0;
  };
  Points points;

  struct Flow {
    /// A point whose forward-backward error exceeds this (work pixels) is
    /// lost: flow that does not retrace its path is unreliable.
    double fbThreshold = 1.5;
    /// Every this many frames all points are re-matched against frame 0
    /// (warped by each bone's motion): removes drift, re-acquires points
    /// after an occlusion. 1 = every frame.
    int rematchInterval = 1;
  };
  Flow flow;

  struct Search {
    /// Before the flow, the whole character's shift from the previous frame
    /// by a coarse masked template match, for motions too fast for the flow
    /// (jumps). Needs mode Best: it is verified against the dense flow.
    bool coarseShift = true;
    /// The coarse shift is dropped when the flow without it explains clearly
    /// more points: flat colours make the coarse match tie anywhere.
    bool coarseShiftVerify = true;
    /// Each limb bone turned about its parent joint and scored by frame 0's
    /// grey values, for limbs turning faster than the flow follows.
    bool boneSearch = true;
  };
  Search search;

  struct Visibility {
    /// A joint is hidden when points of other parts cover its position;
    /// false: hidden only when its own points are lost.
    bool byCover = true;
    /// The part a point shows is read from frame 0's colour regions (a limb
    /// drawn over its parent owns its pixels); false: its nearest bone.
    bool byRegion = true;
    /// Of the bones hanging off one joint, only the longest keeps the others'
    /// points in its region (the torso keeps the shoulders, a neck drawn over
    /// them does not); false: every sibling keeps them.
    bool regionSiblingLongestOnly = true;
    /// A point's bone at least this fraction of its region's main bone, with
    /// half its length or more in the region, keeps the point: weak edges
    /// that merge parts do not hand a whole bone away. 0 = off.
    double regionWholeBoneRatio = 0.35;
    /// A point farther than this fraction of the frame-0 skeleton's box
    /// diagonal from its region's main bone keeps its own bone (no part is
    /// that thick: the region merged several). 0 = off.
    double regionMaxReach = 0.2;
    /// A joint whose points all died stays visible while its frame-0 points,
    /// placed by the bones, keep their grey values: flat colours and blur
    /// kill points on parts still in view.
    bool lostAppearanceCheck = true;
    /// Grey levels within which such a point keeps its value.
    double lostAgreeGrey = 12;
    /// Fraction of the joint's points that must keep their value.
    double lostAgreeFraction = 0.6;
  };
  Visibility visibility;

  struct Redetect {
    /// When tracking is lost, frame 0's character is searched for over the
    /// whole frame (turned over +-60 degrees) and tracking resumes there.
    bool enabled = true;
    /// Rotation step of that search, degrees: finer finds more, costs more.
    double stepDegrees = 7.5;
    /// Failed searches back off (1, 2, 4 .. maxWait frames between tries), so
    /// a clip whose points merely look lost does not pay for one every frame.
    int maxWait = 1;
  };
  Redetect redetect;

  struct Camera {
    /// A moving camera (pan, zoom, roll) is compensated: the tracker works in
    /// frame 0's camera, each frame warped back by the camera's similarity
    /// estimated from the background. false: the frames as they are.
    bool enabled = true;
    /// The estimate (camera_motion.h): frame 0's background corners tracked
    /// into the frame warped back by the prediction from the last two frames
    /// leave a residual of a few pixels, so LK 15 x 15 on 3 levels and 150
    /// corners suffice (the previous frame's corners, tracked without a
    /// prediction, use at least 21 x 21 on 4 levels).
    CameraMotionOptions estimate = trackerCameraEstimate();
  };
  Camera camera;

  /// The most accurate tracker (the defaults).
  static TrackOptions best();
  /// Faster than real time: Lucas-Kanade on fewer points, re-matched every 4
  /// frames, no coarse shift, no re-detection (Lucas-Kanade's sparse points
  /// look lost on ordinary clips, so the search would run often).
  static TrackOptions fast();
  /// best() or fast().
  static TrackOptions preset(TrackerMode mode);

  /// Throws std::invalid_argument naming the first option out of range
  /// ("TrackOptions::flow.fbThreshold must be finite and > 0 (got -1)"); the
  /// camera estimate's as CameraMotionOptions::check() does.
  void check() const;

 private:
  static CameraMotionOptions trackerCameraEstimate();
};

}  // namespace sketchanim
