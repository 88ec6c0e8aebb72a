#include "sketchanim/tracking/smooth_tracks.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace sketchanim {

void smoothTracks(Tracks& t, double sigmaFrames) {
  const int F = t.frameCount(), J = t.jointCount();
  if (!(sigmaFrames > 0) || F < 3) return;
  const int R = int(std::ceil(2.5 * sigmaFrames));
  std::vector<double> g(R + 1);
  for (int d = 0; d <= R; ++d) g[d] = std::exp(-0.5 * d * d / (sigmaFrames * sigmaFrames));
  std::vector<Eigen::MatrixX2d> out = t.positions;
  for (int f = 1; f < F; ++f) {
    for (int j = 0; j < J; ++j) {
      // Centred window (no lag), truncated at the clip's ends symmetrically so
      // that a constant velocity is reproduced exactly.
      int r = std::min({R, f, F - 1 - f});
      Eigen::RowVector2d sum = Eigen::RowVector2d::Zero();
      double sw = 0;
      for (int d = -r; d <= r; ++d) {
        double w = g[std::abs(d)] * (t.visible[f + d][j] == t.visible[f][j] ? 1.0 : 0.25);
        sum += w * t.positions[f + d].row(j);
        sw += w;
      }
      out[f].row(j) = sum / sw;
    }
  }
  t.positions.swap(out);
}

}  // namespace sketchanim
