// Offline temporal smoothing of finished tracks.
#pragma once
#include "sketchanim/core/tracks.h"

namespace sketchanim {

/// A centred Gaussian of sigmaFrames frames (no lag; frame 0 kept exactly;
/// neighbours whose visibility differs weigh a quarter). sigmaFrames <= 0
/// does nothing. Measured on the low-fps synthetic clips it costs accuracy
/// (it cuts corners), so the tracker does not apply it.
void smoothTracks(Tracks& tracks, double sigmaFrames);

}  // namespace sketchanim
