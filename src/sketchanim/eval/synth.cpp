// Synthetic ground truth generator (see synth.h). Layout of this file:
//  1. deterministic random numbers and value noise
//  2. rigs (skeleton topology, bone lengths), parts, forward kinematics
//  3. characters per kind (biped, quadruped, lamp, tree, plant)
//  4. motions
//  5. textures and the part rasteriser (supersampled, depth ordered)
//  6. backgrounds, frames, the case, JSON, overlays
#include "sketchanim/eval/synth.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

#include "sketchanim/core/option_check.h"

namespace sketchanim {

// ---------------------------------------------------------------------------
// 1. Random numbers: raw mt19937_64 bits turned into numbers by our own code,
// so results do not depend on the standard library's distributions.
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Rng {
  std::mt19937_64 g;
  explicit Rng(std::uint64_t seed) : g(seed) {}
  double uni() { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
  double uni(double a, double b) { return a + (b - a) * uni(); }
  int integer(int lo, int hi) {  // inclusive
    return lo + static_cast<int>(g() % static_cast<std::uint64_t>(hi - lo + 1));
  }
  bool chance(double p) { return uni() < p; }
  double normal() {
    double u1 = 1.0 - uni();
    double u2 = uni();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  double sign() { return chance(0.5) ? 1.0 : -1.0; }
};

std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

double hash01(std::int64_t x, std::int64_t y, std::uint64_t seed) {
  std::uint64_t h = mix64(seed ^ mix64(static_cast<std::uint64_t>(x) * 0x632BE59BD9B4E019ull +
                                       static_cast<std::uint64_t>(y)));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

double valueNoise(double x, double y, std::uint64_t seed) {
  double fx = std::floor(x), fy = std::floor(y);
  auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  double tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  double a = hash01(ix, iy, seed), b = hash01(ix + 1, iy, seed);
  double c = hash01(ix, iy + 1, seed), d = hash01(ix + 1, iy + 1, seed);
  return (a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty;
}

double fbm(double x, double y, std::uint64_t seed, int octaves) {
  double sum = 0, amp = 0.5, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * valueNoise(x, y, seed + 977 * o);
    norm += amp;
    x *= 2.03;
    y *= 2.03;
    amp *= 0.5;
  }
  return sum / norm;
}

cv::Vec3b clampColour(double b, double g, double r) {
  auto c = [](double v) { return static_cast<uchar>(std::clamp(std::lround(v), 0L, 255L)); };
  return {c(b), c(g), c(r)};
}

cv::Vec3b scaleColour(const cv::Vec3b& c, double f) { return clampColour(c[0] * f, c[1] * f, c[2] * f); }

// ---------------------------------------------------------------------------
// 2. Rigs and parts.

using Vec2 = Eigen::Vector2d;
using Affine = Eigen::Matrix<double, 2, 3>;  // [A | t]: x' = A x + t

Vec2 apply(const Affine& a, const Vec2& p) { return a.leftCols<2>() * p + a.col(2); }
Affine compose(const Affine& a, const Affine& b) {  // a after b
  Affine r;
  r.leftCols<2>() = a.leftCols<2>() * b.leftCols<2>();
  r.col(2) = a.leftCols<2>() * b.col(2) + a.col(2);
  return r;
}
Eigen::Matrix2d rot(double a) {
  Eigen::Matrix2d r;
  r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return r;
}
Vec2 dir(double a) { return {std::cos(a), std::sin(a)}; }

struct Rig {
  std::vector<std::string> names;
  std::vector<int> parent;      // -1 for the root
  std::vector<double> length;   // bone length to the parent (character units)
  std::vector<double> rest;     // rest local angle (bone angle minus the parent bone's angle)
  std::vector<int> order;       // parents before children
  int root = 0;

  int count() const { return static_cast<int>(names.size()); }
  int idx(const std::string& n) const {
    for (int i = 0; i < count(); ++i)
      if (names[i] == n) return i;
    throw std::logic_error("synth: no joint " + n);
  }
  void finish() {
    order.clear();
    std::vector<bool> done(count(), false);
    for (int i = 0; i < count(); ++i)
      if (parent[i] < 0) root = i;
    order.push_back(root);
    done[root] = true;
    while (static_cast<int>(order.size()) < count()) {
      for (int i = 0; i < count(); ++i)
        if (!done[i] && done[parent[i]]) {
          order.push_back(i);
          done[i] = true;
        }
    }
  }
  // Sets rest local angles from absolute bone angles.
  void setRestFromAbsolute(const std::vector<double>& absAngle) {
    rest.assign(count(), 0.0);
    for (int j = 0; j < count(); ++j) {
      if (parent[j] < 0) continue;
      int p = parent[j];
      rest[j] = absAngle[j] - (parent[p] < 0 ? 0.0 : absAngle[p]);
    }
  }
  Eigen::MatrixX2i bones() const {  // (parent, child), in child index order
    Eigen::MatrixX2i b(count() - 1, 2);
    int r = 0;
    for (int j = 0; j < count(); ++j)
      if (parent[j] >= 0) b.row(r++) << parent[j], j;
    return b;
  }
  std::vector<double> boneLengths() const {
    std::vector<double> l;
    for (int j = 0; j < count(); ++j)
      if (parent[j] >= 0) l.push_back(length[j]);
    return l;
  }
};

enum class Style { Marker, Flat, Photo };

struct Part {
  int joint = 0;            // frame: origin at parent[joint], x axis towards joint
  Eigen::MatrixX2d local;   // outline polygon in the frame (character units)
  int depth = 0;            // drawing order (low first)
  std::vector<int> owns;    // joints this part belongs to
  cv::Vec3b colour{128, 128, 128};
  double outlinePx = 2;     // outline width in output pixels (0: none)
  cv::Vec3b outlineColour{30, 30, 30};
  double outlineVar = 0;    // relative width variation along the outline
  int face = 0;             // 1: biped face, 2: animal eye (drawn into the texture)
  Vec2 faceCentre{0, 0};
  double faceRadius = 0;
  int pattern = -1;         // photo style pattern (-1: random)
  std::uint64_t seed = 0;
  // Texture (made once, in the part's frame).
  cv::Mat texture;          // CV_8UC3
  double texScale = 1;      // texture pixels per character unit
  Vec2 texOrigin{0, 0};     // local point of texture pixel (0,0)'s corner
};

struct Character {
  Rig rig;
  std::vector<Part> parts;  // sorted by depth when finished
  Style style = Style::Marker;
  double charHeight = 200;  // rough size, character units
};

Eigen::MatrixX2d capsulePoly(double a0, double a1, double r0, double r1, int n = 14) {
  Eigen::MatrixX2d p(2 * n + 2, 2);
  int k = 0;
  for (int i = 0; i <= n; ++i) {  // end cap at a1, from -90 to +90 degrees
    double t = -kPi / 2 + kPi * i / n;
    p.row(k++) << a1 + r1 * std::cos(t), r1 * std::sin(t);
  }
  for (int i = 0; i <= n; ++i) {  // start cap at a0, from 90 to 270
    double t = kPi / 2 + kPi * i / n;
    p.row(k++) << a0 + r0 * std::cos(t), r0 * std::sin(t);
  }
  return p;
}

Eigen::MatrixX2d ellipsePoly(Vec2 c, double rx, double ry, double angle = 0, int n = 40) {
  Eigen::MatrixX2d p(n, 2);
  Eigen::Matrix2d r = rot(angle);
  for (int i = 0; i < n; ++i) {
    double t = 2 * kPi * i / n;
    Vec2 q = c + r * Vec2(rx * std::cos(t), ry * std::sin(t));
    p.row(i) = q.transpose();
  }
  return p;
}

// Chaikin corner cutting (closed polygon), iterations times.
Eigen::MatrixX2d smoothPoly(Eigen::MatrixX2d p, int iterations) {
  for (int it = 0; it < iterations; ++it) {
    int n = static_cast<int>(p.rows());
    Eigen::MatrixX2d q(2 * n, 2);
    for (int i = 0; i < n; ++i) {
      Eigen::RowVector2d a = p.row(i), b = p.row((i + 1) % n);
      q.row(2 * i) = 0.75 * a + 0.25 * b;
      q.row(2 * i + 1) = 0.25 * a + 0.75 * b;
    }
    p = q;
  }
  return p;
}

Eigen::MatrixX2d polyFrom(std::initializer_list<std::pair<double, double>> pts) {
  Eigen::MatrixX2d p(static_cast<int>(pts.size()), 2);
  int i = 0;
  for (auto& [x, y] : pts) p.row(i++) << x, y;
  return p;
}

// Per-joint bone angles (absolute, character frame) and positions from local angles.
void forwardKinematics(const Rig& rig, const std::vector<double>& local, const Vec2& rootPos,
                       std::vector<double>& absAngle, std::vector<Vec2>& pos) {
  int n = rig.count();
  absAngle.assign(n, 0.0);
  pos.assign(n, Vec2::Zero());
  for (int j : rig.order) {
    int p = rig.parent[j];
    if (p < 0) {
      pos[j] = rootPos;
      continue;
    }
    double base = rig.parent[p] < 0 ? 0.0 : absAngle[p];
    absAngle[j] = base + local[j];
    pos[j] = pos[p] + rig.length[j] * dir(absAngle[j]);
  }
}

// A pose: local angles, root position (character units) and the global
// transform (translation in character units, rotation, scale).
struct Pose {
  std::vector<double> local;
  Vec2 root{0, 0};
  Vec2 trans{0, 0};
  double rotation = 0;
  double scale = 1;
};

// Where a character sits in an image: image = c + k * (trans + scale * R * M * p).
struct Placement {
  double k = 1;
  Vec2 c{0, 0};
  double mirror = 1;
};

Affine globalAffine(const Placement& pl, const Pose& pose) {
  Eigen::Matrix2d m = Eigen::Matrix2d::Identity();
  m(0, 0) = pl.mirror;
  Affine a;
  a.leftCols<2>() = pl.k * pose.scale * rot(pose.rotation) * m;
  a.col(2) = pl.c + pl.k * pose.trans;
  return a;
}

struct Posed {
  std::vector<Vec2> joints;       // image pixels
  std::vector<Affine> partAffine; // part frame -> image pixels
};

Posed posePoints(const Character& ch, const Placement& pl, const Pose& pose) {
  std::vector<double> absA;
  std::vector<Vec2> pos;
  forwardKinematics(ch.rig, pose.local, pose.root, absA, pos);
  Affine g = globalAffine(pl, pose);
  Posed out;
  for (auto& p : pos) out.joints.push_back(apply(g, p));
  for (const Part& part : ch.parts) {
    int j = part.joint, p = ch.rig.parent[j];
    Affine f;
    f.leftCols<2>() = rot(absA[j]);
    f.col(2) = pos[p];
    out.partAffine.push_back(compose(g, f));
  }
  return out;
}

// ---------------------------------------------------------------------------
// 3. Characters.

struct Palette {
  std::vector<cv::Vec3b> colours;  // BGR
};

const std::vector<cv::Vec3b>& markerColours() {
  static const std::vector<cv::Vec3b> c = {
      {60, 60, 220},   {40, 140, 250},  {50, 210, 250},  {70, 190, 90},   {60, 150, 40},
      {200, 120, 40},  {220, 170, 90},  {170, 80, 150},  {170, 130, 240}, {40, 80, 140},
      {140, 140, 140}, {110, 170, 230}, {150, 200, 250}, {90, 60, 200},   {160, 210, 120}};
  return c;
}
const std::vector<cv::Vec3b>& skinColours() {
  static const std::vector<cv::Vec3b> c = {
      {170, 200, 245}, {150, 185, 235}, {120, 160, 215}, {90, 120, 170}, {185, 215, 250}};
  return c;
}

cv::Vec3b pick(Rng& rng, const std::vector<cv::Vec3b>& v) {
  return v[rng.integer(0, static_cast<int>(v.size()) - 1)];
}

cv::Vec3b randomColour(Rng& rng, Style style) {
  if (style == Style::Marker) return pick(rng, markerColours());
  // Cartoon / photo: any hue, medium saturation.
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(rng.integer(0, 179), rng.integer(90, 230), rng.integer(110, 240)));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  return bgr.at<cv::Vec3b>(0, 0);
}

cv::Vec3b randomSkin(Rng& rng, Style style) {
  cv::Vec3b c = pick(rng, skinColours());
  if (style != Style::Marker) c = randomColour(rng, style);  // video characters: any colour
  return c;
}

struct Outline {
  double px = 2;
  cv::Vec3b colour{30, 30, 30};
  double var = 0;
};

Outline randomOutline(Rng& rng, Style style) {
  Outline o;
  if (style == Style::Marker) {
    o.px = rng.uni(1.6, 4.5);
    int t = rng.integer(0, 3);
    o.colour = t == 0 ? cv::Vec3b(25, 25, 25)
             : t == 1 ? cv::Vec3b(80, 80, 85)
             : t == 2 ? cv::Vec3b(30, 45, 70)
                      : cv::Vec3b(70, 40, 40);
    o.var = rng.uni(0.25, 0.6);
  } else if (style == Style::Flat) {
    o.px = rng.uni(1.0, 2.8);
    o.colour = cv::Vec3b(20, 20, 20);
    o.var = 0.05;
  } else {
    o.px = rng.chance(0.5) ? 0.0 : rng.uni(0.8, 1.6);
    o.colour = cv::Vec3b(40, 40, 40);
    o.var = 0.0;
  }
  return o;
}

Part makePart(int joint, Eigen::MatrixX2d local, int depth, std::vector<int> owns, cv::Vec3b colour,
              const Outline& o) {
  Part p;
  p.joint = joint;
  p.local = std::move(local);
  p.depth = depth;
  p.owns = std::move(owns);
  p.colour = colour;
  p.outlinePx = o.px;
  p.outlineColour = o.colour;
  p.outlineVar = o.var;
  return p;
}

// Joint names and parents per kind (the same for sketch and video).
Rig bipedRig() {
  Rig r;
  r.names = {"head",  "neck",   "pelvis",  "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow",
             "r_wrist", "l_hip", "l_knee", "l_ankle",    "r_hip",   "r_knee",  "r_ankle"};
  r.parent = {1, 2, -1, 1, 3, 4, 1, 6, 7, 2, 9, 10, 2, 12, 13};
  r.finish();
  return r;
}

Rig quadrupedRig() {
  Rig r;
  r.names = {"head",     "neck",    "withers",     "hips",     "tail",    "fl_shoulder",
             "fl_knee",  "fl_foot", "fr_shoulder", "fr_knee",  "fr_foot", "rl_hip",
             "rl_knee",  "rl_foot", "rr_hip",      "rr_knee",  "rr_foot"};
  r.parent = {1, 2, -1, 2, 3, 2, 5, 6, 2, 8, 9, 3, 11, 12, 3, 14, 15};
  r.finish();
  return r;
}

Rig inanimateRig(const std::string& variant) {
  Rig r;
  if (variant == "lamp") {
    r.names = {"base", "pivot", "elbow", "neck", "shade"};
    r.parent = {-1, 0, 1, 2, 3};
  } else if (variant == "tree") {
    r.names = {"base", "trunk", "fork", "branch_l", "branch_r", "top"};
    r.parent = {-1, 0, 1, 2, 2, 2};
  } else {
    r.names = {"base", "stem", "flower", "leaf_l", "leaf_r"};
    r.parent = {-1, 0, 1, 1, 1};
  }
  r.finish();
  return r;
}

Character buildBiped(Rng& rng, Style style) {
  Character ch;
  ch.style = style;
  Rig& r = ch.rig;
  r = bipedRig();
  int head = 0, neck = 1, pelvis = 2, ls = 3, le = 4, lw = 5, rs = 6, re = 7, rw = 8, lh = 9, lk = 10,
      la = 11, rh = 12, rk = 13, ra = 14;
  double T = rng.uni(45, 80), H = rng.uni(18, 34), Hr = rng.uni(15, 30), Sw = rng.uni(14, 28);
  double Ua = rng.uni(26, 50), Fa = rng.uni(22, 46), Hw = rng.uni(9, 20), Th = rng.uni(30, 62),
         Sh = rng.uni(28, 58);
  double armR = rng.uni(4.5, 10), legR = rng.uni(6, 13);
  r.length.assign(15, 0.0);
  r.length[neck] = T;
  r.length[head] = H;
  r.length[ls] = r.length[rs] = Sw;
  r.length[le] = r.length[re] = Ua;
  r.length[lw] = r.length[rw] = Fa;
  r.length[lh] = r.length[rh] = Hw;
  r.length[lk] = r.length[rk] = Th;
  r.length[la] = r.length[ra] = Sh;
  // Rest pose (the sketch's pose; the video's is set by the motion).
  std::vector<double> a(15, 0.0);
  double up = -kPi / 2, down = kPi / 2;
  a[neck] = up + rng.uni(-0.05, 0.05);
  a[head] = up + rng.uni(-0.15, 0.15);
  double sDrop = rng.uni(0.25, 0.6);
  a[ls] = kPi - sDrop;
  a[rs] = sDrop;
  double armOut = rng.uni(0.25, 1.3);
  a[le] = down + armOut + rng.uni(-0.15, 0.15);
  a[lw] = a[le] + rng.uni(-0.5, 0.4);
  double armOut2 = rng.chance(0.5) ? armOut : rng.uni(0.25, 1.3);
  a[re] = down - armOut2 + rng.uni(-0.15, 0.15);
  a[rw] = a[re] + rng.uni(-0.4, 0.5);
  double hipDrop = rng.uni(0.4, 0.9);
  a[lh] = kPi - hipDrop;
  a[rh] = hipDrop;
  double legOut = rng.uni(0.02, 0.3);
  a[lk] = down + legOut;
  a[la] = a[lk] + rng.uni(-0.15, 0.1);
  a[rk] = down - legOut;
  a[ra] = a[rk] + rng.uni(-0.1, 0.15);
  r.setRestFromAbsolute(a);
  ch.charHeight = Th + Sh + T + H + Hr;

  // Parts.
  Outline o = randomOutline(rng, style);
  cv::Vec3b skin = randomSkin(rng, style), shirt = randomColour(rng, style), pants = randomColour(rng, style),
            shoes = randomColour(rng, style), hair = style == Style::Marker ? pick(rng, {{40, 40, 40}, {30, 60, 110}, {50, 110, 180}, {20, 20, 20}}) : randomColour(rng, style);
  bool sleeves = rng.chance(0.5);
  // Torso in the frame of bone pelvis->neck (x up the body, y across).
  double shX = Sw * std::cos(sDrop) + armR * 0.9, hipX = Hw * std::cos(hipDrop) + legR * 1.0;
  double shY = Sw * std::sin(sDrop), hipY = Hw * std::sin(hipDrop);
  double top = T + std::max(6.0, Hr * 0.25), bottom = -hipY - legR * 0.6;
  double topW = shX + 2.0, botW = std::max(hipX + 2.0, shX * rng.uni(0.6, 1.1));
  (void)shY;
  Eigen::MatrixX2d torso;
  if (rng.chance(0.6)) {
    torso = smoothPoly(polyFrom({{bottom, -botW}, {top - 0.5 * shY, -topW}, {top, -topW * 0.6}, {top, topW * 0.6},
                                 {top - 0.5 * shY, topW}, {bottom, botW}}), 3);
  } else {
    double cx = 0.5 * (top + bottom), rx = 0.5 * (top - bottom) * 1.05;
    torso = ellipsePoly({cx, 0}, rx, std::max(topW, botW) * 1.05);
  }
  std::vector<int> torsoOwns = {neck, pelvis, ls, rs, lh, rh};
  // Depths (low first): far (left) limbs, neck, torso, head, near (right) limbs.
  ch.parts.push_back(makePart(lw, capsulePoly(0, Fa, armR, armR * 0.85), 0, {le, lw},
                              sleeves ? skin : shirt, o));
  ch.parts.push_back(makePart(lw, ellipsePoly({Fa + armR * 0.6, 0}, armR * 1.35, armR * 1.2), 1, {lw}, skin, o));
  ch.parts.push_back(makePart(le, capsulePoly(0, Ua, armR * 1.15, armR), 2, {ls, le}, shirt, o));
  ch.parts.push_back(makePart(la, capsulePoly(0, Sh, legR, legR * 0.85), 3, {lk, la}, pants, o));
  ch.parts.push_back(makePart(la, ellipsePoly({Sh + legR * 0.4, -legR * 0.5}, legR * 0.95, legR * 1.5), 4, {la}, shoes, o));
  ch.parts.push_back(makePart(lk, capsulePoly(0, Th, legR * 1.2, legR), 5, {lh, lk}, pants, o));
  ch.parts.push_back(makePart(head, capsulePoly(0, H * 0.6, Hr * 0.33, Hr * 0.33), 6, {neck, head}, skin, o));
  ch.parts.push_back(makePart(neck, torso, 7, torsoOwns, shirt, o));
  {
    Part hp = makePart(head, ellipsePoly({H, 0}, Hr * rng.uni(1.0, 1.2), Hr), 9, {neck, head}, skin, o);
    hp.face = 1;
    hp.faceCentre = {H, 0};
    hp.faceRadius = Hr;
    ch.parts.push_back(hp);
    // Hair: a cap over the top (+x) of the head.
    double hr = Hr * 1.08;
    Eigen::MatrixX2d cap(26, 2);
    for (int i = 0; i < 26; ++i) {
      double t = -kPi * 0.6 + 1.2 * kPi * i / 25.0;
      cap.row(i) << H + hr * 1.1 * std::cos(t), hr * std::sin(t);
    }
    ch.parts.push_back(makePart(head, smoothPoly(cap, 1), 10, {head}, hair, o));
  }
  ch.parts.push_back(makePart(rk, capsulePoly(0, Th, legR * 1.2, legR), 11, {rh, rk}, pants, o));
  ch.parts.push_back(makePart(ra, capsulePoly(0, Sh, legR, legR * 0.85), 12, {rk, ra}, pants, o));
  ch.parts.push_back(makePart(ra, ellipsePoly({Sh + legR * 0.4, legR * 0.5}, legR * 0.95, legR * 1.5), 13, {ra}, shoes, o));
  ch.parts.push_back(makePart(re, capsulePoly(0, Ua, armR * 1.15, armR), 14, {rs, re}, shirt, o));
  ch.parts.push_back(makePart(rw, capsulePoly(0, Fa, armR, armR * 0.85), 15, {re, rw}, sleeves ? skin : shirt, o));
  ch.parts.push_back(makePart(rw, ellipsePoly({Fa + armR * 0.6, 0}, armR * 1.35, armR * 1.2), 16, {rw}, skin, o));
  return ch;
}

Character buildQuadruped(Rng& rng, Style style) {
  Character ch;
  ch.style = style;
  Rig& r = ch.rig;
  r = quadrupedRig();
  int head = 0, neck = 1, withers = 2, hips = 3, tail = 4;
  double Lb = rng.uni(60, 115), D = rng.uni(16, 32), Ln = rng.uni(22, 50), Lh = rng.uni(14, 30),
         Hr = rng.uni(9, 18), Lt = rng.uni(20, 60), Lu = rng.uni(22, 46), Ll = rng.uni(20, 42);
  double legR = rng.uni(4, 8.5), sh = 0.45 * D;
  r.length.assign(17, 0.0);
  r.length[hips] = Lb;
  r.length[neck] = Ln;
  r.length[head] = Lh;
  r.length[tail] = Lt;
  std::vector<double> a(17, 0.0);
  double down = kPi / 2;
  a[hips] = kPi + rng.uni(-0.06, 0.06);
  a[neck] = -kPi / 4 + rng.uni(-0.35, 0.3);
  a[head] = rng.uni(-0.5, 0.4);
  a[tail] = kPi + rng.uni(-0.7, 0.5);
  double legOut = rng.uni(0.0, 0.25);
  for (int leg = 0; leg < 4; ++leg) {
    int s = 5 + 3 * leg;
    bool front = leg < 2, far = (leg % 2) == 0;
    r.length[s] = sh;
    r.length[s + 1] = Lu * (front ? 1.0 : 1.08);
    r.length[s + 2] = Ll;
    // Far legs sit a little behind the near ones so both pairs show.
    double off = far ? 0.9 : -0.5;
    a[s] = down + off;
    double splay = front ? -legOut : legOut;
    a[s + 1] = down + splay + (far ? 0.12 : -0.08);
    a[s + 2] = a[s + 1] + (front ? rng.uni(-0.1, 0.15) : rng.uni(-0.2, 0.05));
  }
  r.setRestFromAbsolute(a);
  ch.charHeight = D * 2 + Lu + Ll + Ln * 0.7 + Hr;

  Outline o = randomOutline(rng, style);
  cv::Vec3b body = randomColour(rng, style), legC = scaleColour(body, rng.uni(0.8, 1.0));
  cv::Vec3b farC = scaleColour(legC, 0.82), hoof = style == Style::Marker ? cv::Vec3b(40, 50, 60) : randomColour(rng, style);
  cv::Vec3b headC = rng.chance(0.7) ? body : randomColour(rng, style);
  double rx = Lb / 2 + 0.8 * D;
  auto addLeg = [&](int leg, int depthBase, cv::Vec3b c) {
    int s = 5 + 3 * leg;
    double lu = r.length[s + 1];
    ch.parts.push_back(makePart(s + 1, capsulePoly(0, lu, legR * 1.45, legR), depthBase, {s, s + 1}, c, o));
    ch.parts.push_back(makePart(s + 2, capsulePoly(0, Ll, legR, legR * 0.8), depthBase + 1, {s + 1, s + 2}, c, o));
    ch.parts.push_back(makePart(s + 2, ellipsePoly({Ll + legR * 0.3, 0}, legR * 0.9, legR * 1.2), depthBase + 2,
                                {s + 2}, hoof, o));
  };
  addLeg(0, 0, farC);  // fl (far)
  addLeg(2, 3, farC);  // rl (far)
  ch.parts.push_back(makePart(tail, capsulePoly(0, Lt, D * 0.28, D * 0.09), 6, {hips, tail}, body, o));
  ch.parts.push_back(makePart(hips, ellipsePoly({Lb / 2, 0}, rx, D), 7, {withers, hips, 5, 8, 11, 14}, body, o));
  ch.parts.push_back(makePart(neck, capsulePoly(0, Ln, D * 0.7, D * 0.45), 8, {withers, neck}, body, o));
  {
    // Head frame: x from neck towards head; for a head pointing right, -y is up.
    Part hp = makePart(head, ellipsePoly({Lh, 0}, Hr * 1.25, Hr), 10, {neck, head}, headC, o);
    hp.face = 2;
    hp.faceCentre = {Lh + Hr * 0.3, -Hr * 0.35};
    hp.faceRadius = Hr;
    ch.parts.push_back(makePart(head, polyFrom({{Lh - Hr * 0.6, -Hr * 0.6}, {Lh - Hr * 0.9, -Hr * 1.8},
                                                {Lh - Hr * 0.05, -Hr * 0.8}}),
                                9, {head}, scaleColour(headC, 0.85), o));
    ch.parts.push_back(hp);
    ch.parts.push_back(makePart(head, ellipsePoly({Lh + Hr * 1.1, Hr * 0.25}, Hr * 0.75, Hr * 0.55), 11, {head},
                                scaleColour(headC, 1.1), o));
  }
  addLeg(1, 12, legC);  // fr (near)
  addLeg(3, 15, legC);  // rr (near)
  return ch;
}

Character buildInanimate(Rng& rng, Style style, const std::string& variant) {
  Character ch;
  ch.style = style;
  Rig& r = ch.rig;
  r = inanimateRig(variant);
  Outline o = randomOutline(rng, style);
  std::vector<double> a(r.count(), 0.0);
  r.length.assign(r.count(), 0.0);
  double up = -kPi / 2;
  if (variant == "lamp") {
    double Lp = rng.uni(10, 18), La = rng.uni(45, 80), Lb = rng.uni(40, 75), Ls = rng.uni(22, 38);
    double Bw = rng.uni(22, 38), armR = rng.uni(3, 6);
    r.length = {0, Lp, La, Lb, Ls};
    a[1] = up;
    a[2] = up + rng.uni(0.25, 0.7);
    a[3] = up - rng.uni(0.3, 0.8);
    a[4] = rng.uni(0.1, 0.8);
    r.setRestFromAbsolute(a);
    ch.charHeight = Lp + La + Lb;
    cv::Vec3b metal = randomColour(rng, style), shade = randomColour(rng, style);
    ch.parts.push_back(makePart(1, ellipsePoly({Lp * 0.2, 0}, Lp * 0.65, Bw), 0, {0, 1}, metal, o));
    ch.parts.push_back(makePart(2, capsulePoly(0, La, armR * 1.2, armR), 1, {1, 2}, metal, o));
    ch.parts.push_back(makePart(3, capsulePoly(0, Lb, armR, armR), 2, {2, 3}, metal, o));
    ch.parts.push_back(makePart(3, ellipsePoly({0, 0}, armR * 1.9, armR * 1.9), 3, {2}, scaleColour(metal, 0.8), o));
    ch.parts.push_back(makePart(4, ellipsePoly({Ls * 1.0, 0}, Ls * 0.25, Ls * 0.45), 4, {4},
                                cv::Vec3b(120, 230, 250), o));
    ch.parts.push_back(makePart(4, smoothPoly(polyFrom({{-Ls * 0.15, -Ls * 0.2}, {-Ls * 0.15, Ls * 0.2},
                                                        {Ls * 0.95, Ls * 0.75}, {Ls * 0.95, -Ls * 0.75}}), 1),
                                5, {3, 4}, shade, o));
  } else if (variant == "tree") {
    double L1 = rng.uni(35, 60), L2 = rng.uni(25, 45), Lb1 = rng.uni(25, 50), Lb2 = rng.uni(25, 50),
           Lt = rng.uni(25, 50), tr = rng.uni(6, 12), fr = rng.uni(18, 32);
    r.length = {0, L1, L2, Lb1, Lb2, Lt};
    a[1] = up + rng.uni(-0.08, 0.08);
    a[2] = a[1] + rng.uni(-0.12, 0.12);
    a[3] = up - rng.uni(0.6, 1.1);
    a[4] = up + rng.uni(0.6, 1.1);
    a[5] = up + rng.uni(-0.15, 0.15);
    r.setRestFromAbsolute(a);
    ch.charHeight = L1 + L2 + Lt + fr;
    cv::Vec3b bark = style == Style::Marker ? cv::Vec3b(40, 80, 140) : randomColour(rng, style);
    cv::Vec3b leaf = style == Style::Marker ? pick(rng, {{70, 190, 90}, {60, 150, 40}, {160, 210, 120}})
                                            : randomColour(rng, style);
    ch.parts.push_back(makePart(1, capsulePoly(0, L1, tr * 1.3, tr), 0, {0, 1}, bark, o));
    ch.parts.push_back(makePart(2, capsulePoly(0, L2, tr, tr * 0.8), 1, {1, 2}, bark, o));
    for (int b = 3; b <= 5; ++b)
      ch.parts.push_back(makePart(b, capsulePoly(0, r.length[b], tr * 0.7, tr * 0.45), 2, {2, b}, bark, o));
    auto blob = [&](double L, double R, std::uint64_t s) {
      int n = 36;
      Eigen::MatrixX2d p(n, 2);
      for (int i = 0; i < n; ++i) {
        double t = 2 * kPi * i / n;
        double rr = R * (0.85 + 0.3 * valueNoise(std::cos(t) * 2 + 5, std::sin(t) * 2 + 5, s));
        p.row(i) << L + rr * std::cos(t), rr * std::sin(t);
      }
      return p;
    };
    ch.parts.push_back(makePart(3, blob(r.length[3], fr * rng.uni(0.8, 1.1), rng.g()), 3, {3}, leaf, o));
    ch.parts.push_back(makePart(4, blob(r.length[4], fr * rng.uni(0.8, 1.1), rng.g()), 4, {4}, scaleColour(leaf, 0.9), o));
    ch.parts.push_back(makePart(5, blob(r.length[5], fr * rng.uni(0.9, 1.2), rng.g()), 5, {5}, scaleColour(leaf, 1.08), o));
  } else {  // plant
    double Lm = rng.uni(30, 55), Lt = rng.uni(30, 60), Ll = rng.uni(30, 55), Lr = rng.uni(30, 55);
    double ph = rng.uni(22, 38), pw = rng.uni(18, 30), sr = rng.uni(2.5, 4.5), fr = rng.uni(9, 16);
    r.length = {0, Lm, Lt, Ll, Lr};
    a[1] = up + rng.uni(-0.08, 0.08);
    a[2] = up + rng.uni(-0.25, 0.25);
    a[3] = up - rng.uni(0.8, 1.3);
    a[4] = up + rng.uni(0.8, 1.3);
    r.setRestFromAbsolute(a);
    ch.charHeight = Lm + Lt + fr + ph * 0.3;
    cv::Vec3b pot = randomColour(rng, style), stem = style == Style::Marker ? cv::Vec3b(60, 150, 40) : randomColour(rng, style);
    cv::Vec3b petal = randomColour(rng, style);
    auto lens = [&](double L, double w) {
      int n = 16;
      Eigen::MatrixX2d p(2 * n, 2);
      for (int i = 0; i < n; ++i) {
        double t = static_cast<double>(i) / (n - 1);
        p.row(i) << t * L, w * std::sin(kPi * t);
        p.row(2 * n - 1 - i) << t * L, -w * std::sin(kPi * t) * 0.9;
      }
      return p;
    };
    ch.parts.push_back(makePart(1, capsulePoly(0, Lm, sr, sr), 0, {0, 1}, stem, o));
    ch.parts.push_back(makePart(2, capsulePoly(0, Lt, sr, sr * 0.8), 1, {1, 2}, stem, o));
    ch.parts.push_back(makePart(3, lens(Ll, Ll * 0.28), 2, {1, 3}, stem, o));
    ch.parts.push_back(makePart(4, lens(Lr, Lr * 0.28), 3, {1, 4}, scaleColour(stem, 1.1), o));
    // Pot around the base (frame x points up the stem).
    ch.parts.push_back(makePart(1, polyFrom({{-ph * 0.25, -pw * 0.7}, {ph * 0.75, -pw}, {ph * 0.75, pw}, {-ph * 0.25, pw * 0.7}}),
                                4, {0}, pot, o));
    int np = 72, petals = rng.integer(5, 8);
    Eigen::MatrixX2d fl(np, 2);
    for (int i = 0; i < np; ++i) {
      double t = 2 * kPi * i / np, rr = fr * (0.55 + 0.45 * std::abs(std::cos(petals * t / 2)));
      fl.row(i) << Lt + rr * std::cos(t), rr * std::sin(t);
    }
    ch.parts.push_back(makePart(2, fl, 5, {2}, petal, o));
    ch.parts.push_back(makePart(2, ellipsePoly({Lt, 0}, fr * 0.35, fr * 0.35), 6, {2}, cv::Vec3b(40, 200, 250), o));
  }
  return ch;
}

// The part lengths in builders come from the rig; scale by a common unit so
// characters are ~200 units tall whatever the draws. (Not needed: placement fits.)

// Hand-drawn wobble of the outlines (marker style): vertices move along the
// normal by low-frequency noise of their arc position.
void wobbleOutlines(Character& ch, Rng& rng, double amplitude) {
  for (Part& p : ch.parts) {
    std::uint64_t s = rng.g();
    int n = static_cast<int>(p.local.rows());
    Eigen::MatrixX2d q = p.local;
    for (int i = 0; i < n; ++i) {
      Eigen::RowVector2d prev = p.local.row((i + n - 1) % n), next = p.local.row((i + 1) % n);
      Eigen::RowVector2d t = next - prev;
      double len = t.norm();
      if (len < 1e-9) continue;
      Eigen::RowVector2d nrm(-t(1) / len, t(0) / len);
      double w = (valueNoise(i * 0.35, 0.5, s) - 0.5) * 2 * amplitude;
      q.row(i) += w * nrm;
    }
    p.local = q;
  }
}

void sortParts(Character& ch) {
  std::stable_sort(ch.parts.begin(), ch.parts.end(), [](const Part& a, const Part& b) { return a.depth < b.depth; });
}

// ---------------------------------------------------------------------------
// 4. Motions. A motion maps a (fractional) frame index to a pose of the video
// character. Parameters are drawn once per case.

struct MotionParams {
  SynthMotion motion = SynthMotion::Walk;
  int frames = 48;
  double cycles = 2;     // motion cycles over the video
  double amp = 1;        // amplitude factor
  double travel = 0;     // total translation, character units (x), signed
  double drift = 0;      // vertical drift
  double scaleFrom = 1, scaleTo = 1;
  double rot0 = 0, rotAmp = 0, rotCycles = 1;
  double phase = 0;
  std::string variant;
};

// One instant of a motion, what the poses below read: the rig, u in [0, 1]
// over the video, the cycle angle w, the amplitude A and the character's
// height L. set(p, joint, delta) turns a joint's local angle.
struct MotionInstant {
  const Rig& r;
  const MotionParams& mp;
  double u, w, A, L;
  void set(Pose& p, const std::string& n, double delta) const { p.local[r.idx(n)] += delta; }
};

// Biped walk in three-quarter view: shoulders and hips turn towards the body
// axis, legs and arms swing in opposition.
void bipedWalk(const MotionInstant& m, Pose& p) {
  const Rig& r = m.r;
  const double w = m.w, A = m.A;
  double dirx = m.mp.travel >= 0 ? 1.0 : -1.0;  // forward: +x swings legs to smaller angles
  double sl = std::sin(w), sr = std::sin(w + kPi);
  int ls = r.idx("l_shoulder"), rs = r.idx("r_shoulder"), lh = r.idx("l_hip"), rh = r.idx("r_hip");
  double up = r.rest[r.idx("neck")];
  p.local[ls] += 0.45 * (kPi / 2 - up - p.local[ls]);
  p.local[rs] += 0.45 * (kPi / 2 - up - p.local[rs]);
  p.local[lh] += 0.4 * (kPi / 2 - p.local[lh]);
  p.local[rh] += 0.4 * (kPi / 2 - p.local[rh]);
  m.set(p, "l_knee", -dirx * 0.36 * A * sl);
  m.set(p, "r_knee", -dirx * 0.36 * A * sr);
  m.set(p, "l_ankle", dirx * 0.45 * A * std::max(0.0, std::sin(w + kPi / 2)));
  m.set(p, "r_ankle", dirx * 0.45 * A * std::max(0.0, std::sin(w + kPi * 1.5)));
  m.set(p, "l_elbow", dirx * 0.55 * A * sl);
  m.set(p, "r_elbow", dirx * 0.55 * A * sr);
  m.set(p, "l_wrist", -dirx * 0.35 * A * (0.6 + 0.4 * sl));
  m.set(p, "r_wrist", -dirx * 0.35 * A * (0.6 + 0.4 * sr));
  m.set(p, "head", 0.06 * std::sin(w * 2));
  p.root.y() = -0.025 * m.L * std::abs(std::cos(w));
}

// Quadruped gait: trot = diagonal pairs, walk = four beats.
void quadrupedGait(const MotionInstant& m, Pose& p) {
  const double w = m.w, A = m.A;
  bool trot = m.mp.motion == SynthMotion::Trot;
  const char* legs[4] = {"fl", "fr", "rl", "rr"};
  double ph[4] = {0, kPi, trot ? kPi : kPi * 1.5, trot ? 0 : kPi * 0.5};
  for (int i = 0; i < 4; ++i) {
    bool front = i < 2;
    double s = std::sin(w + ph[i]);
    std::string n = legs[i];
    m.set(p, n + "_knee", -0.45 * A * s);
    double bend = std::max(0.0, std::sin(w + ph[i] + kPi / 2));
    m.set(p, n + "_foot", (front ? 0.7 : -0.6) * A * bend);
  }
  m.set(p, "head", 0.12 * std::sin(w * 2));
  m.set(p, "tail", 0.25 * std::sin(w));
  p.root.y() = -0.02 * m.L * std::abs(std::cos(w));
}

// Near (right) arm raised and waving; the other arm swings gently.
void wave(const MotionInstant& m, Pose& p) {
  const Rig& r = m.r;
  const double w = m.w, A = m.A;
  double s = std::sin(w);
  double raise = std::min(1.0, m.u * 6.0);  // raise the arm during the first sixth
  int re = r.idx("r_elbow"), rw = r.idx("r_wrist");
  double target = -kPi / 2 + 0.55;  // upper arm up and out
  double restAbs = r.rest[re] + r.rest[r.idx("r_shoulder")] + r.rest[r.idx("neck")];
  p.local[re] += raise * (target - restAbs) + raise * 0.15 * A * s;
  p.local[rw] = (1 - raise) * r.rest[rw] + raise * (-0.5 - 0.55 * A * s);
  m.set(p, "l_elbow", 0.15 * std::sin(w * 0.5));
  m.set(p, "head", 0.1 * std::sin(w * 0.5));
  m.set(p, "l_knee", 0.05 * std::sin(w * 0.5));
}

// Jumps: crouch, flight, landing per cycle; a biped, a quadruped, or a lamp's
// hop (fold then stretch).
void jump(const MotionInstant& m, Pose& p) {
  const Rig& r = m.r;
  const double A = m.A, L = m.L;
  double ph = std::fmod(m.mp.cycles * m.u, 1.0);  // 0..1 per jump
  double crouch = 0, air = 0;
  if (ph < 0.3) crouch = std::sin(ph / 0.3 * kPi);
  else if (ph < 0.8) air = std::sin((ph - 0.3) / 0.5 * kPi);
  else crouch = 0.6 * std::sin((ph - 0.8) / 0.2 * kPi);
  if (m.mp.variant == "biped") {
    m.set(p, "l_knee", 0.55 * A * crouch - 0.1 * air);
    m.set(p, "l_ankle", -1.0 * A * crouch);
    m.set(p, "r_knee", -0.55 * A * crouch + 0.1 * air);
    m.set(p, "r_ankle", 1.0 * A * crouch);
    m.set(p, "l_elbow", 1.4 * A * air - 0.3 * crouch);
    m.set(p, "r_elbow", -1.4 * A * air + 0.3 * crouch);
    m.set(p, "l_wrist", -0.4 * air);
    m.set(p, "r_wrist", 0.4 * air);
    double legLen = r.length[r.idx("l_knee")] + r.length[r.idx("l_ankle")];
    p.root.y() = 0.25 * legLen * crouch - 0.45 * L * air;
  } else if (m.mp.variant == "quadruped") {
    for (std::string n : {"fl", "fr"}) {
      m.set(p, n + "_knee", -0.6 * A * air + 0.3 * crouch);
      m.set(p, n + "_foot", 0.9 * A * crouch + 0.5 * air);
    }
    for (std::string n : {"rl", "rr"}) {
      m.set(p, n + "_knee", 0.6 * A * air - 0.3 * crouch);
      m.set(p, n + "_foot", -0.8 * A * crouch);
    }
    m.set(p, "tail", -0.4 * air);
    m.set(p, "neck", -0.15 * air + 0.1 * crouch);
    p.root.y() = 0.12 * L * crouch - 0.4 * L * air;
    p.rotation += -0.12 * air * (m.mp.travel >= 0 ? 1 : -1);
  } else {
    m.set(p, "elbow", -0.5 * A * crouch + 0.2 * air);
    m.set(p, "neck", 0.9 * A * crouch - 0.3 * air);
    m.set(p, "shade", -0.4 * A * crouch + 0.3 * air);
    p.root.y() = -0.45 * L * air;
  }
}

// Swaying in place: a biped rocks, a quadruped nods and wags, an inanimate
// chain bends more up the chain with a lag per hop from the root.
void sway(const MotionInstant& m, Pose& p) {
  const Rig& r = m.r;
  const double w = m.w, A = m.A;
  if (m.mp.variant == "biped") {
    double s = std::sin(w);
    p.rotation += 0.08 * A * s;
    m.set(p, "head", -0.15 * A * s);
    m.set(p, "l_elbow", 0.5 * A * std::sin(w + 0.4));
    m.set(p, "r_elbow", 0.5 * A * std::sin(w + 0.4));
    m.set(p, "l_wrist", 0.3 * A * std::sin(w + 1.0));
    m.set(p, "r_wrist", 0.3 * A * std::sin(w + 1.0));
    m.set(p, "l_knee", -0.12 * A * s);
    m.set(p, "r_knee", -0.12 * A * s);
  } else if (m.mp.variant == "quadruped") {
    m.set(p, "neck", 0.35 * A * std::sin(w));
    m.set(p, "head", 0.4 * A * std::sin(w + 0.8));
    m.set(p, "tail", 0.6 * A * std::sin(w * 2));
    m.set(p, "fl_knee", 0.1 * std::sin(w));
    m.set(p, "rr_knee", -0.1 * std::sin(w));
  } else {
    for (int j = 0; j < r.count(); ++j) {
      if (r.parent[j] < 0) continue;
      int hops = 0;
      for (int k = j; r.parent[k] >= 0; k = r.parent[k]) ++hops;
      double amp = (m.mp.variant == "lamp" ? 0.3 : 0.12 + 0.08 * hops) * A;
      p.local[j] += amp * std::sin(w - 0.6 * hops);
    }
  }
}

Pose motionPose(const Character& ch, const MotionParams& mp, double f) {
  Pose p;
  p.local = ch.rig.rest;
  const double u = mp.frames > 1 ? f / (mp.frames - 1) : 0.0;
  const MotionInstant m{ch.rig, mp, u, 2 * kPi * mp.cycles * u + mp.phase, mp.amp, ch.charHeight};
  switch (mp.motion) {
    case SynthMotion::Walk:
    case SynthMotion::Trot:
      if (mp.variant == "biped")
        bipedWalk(m, p);
      else
        quadrupedGait(m, p);
      break;
    case SynthMotion::Wave: wave(m, p); break;
    case SynthMotion::Jump: jump(m, p); break;
    case SynthMotion::Sway: sway(m, p); break;
  }
  p.trans = Vec2(mp.travel * u, mp.drift * u);
  p.scale = mp.scaleFrom + (mp.scaleTo - mp.scaleFrom) * u;
  p.rotation += mp.rot0 + mp.rotAmp * std::sin(2 * kPi * mp.rotCycles * u);
  return p;
}

// ---------------------------------------------------------------------------
// 5. Textures and the rasteriser.

// Fills part.texture for a given texel density (texture pixels per unit).
void makeTexture(Part& part, Style style, double texScale, double outlineUnits, std::uint64_t seed,
                 const cv::Vec3b& paper) {
  Eigen::Vector2d lo = part.local.colwise().minCoeff().transpose(), hi = part.local.colwise().maxCoeff().transpose();
  double pad = outlineUnits + 2.0 / texScale;
  lo.array() -= pad;
  hi.array() += pad;
  double maxSide = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  if (maxSide * texScale > 1600) texScale = 1600 / maxSide;
  int tw = std::max(2, static_cast<int>(std::ceil((hi.x() - lo.x()) * texScale)));
  int th = std::max(2, static_cast<int>(std::ceil((hi.y() - lo.y()) * texScale)));
  part.texScale = texScale;
  part.texOrigin = lo;
  part.texture.create(th, tw, CV_8UC3);
  Rng rng(seed);
  const cv::Vec3b base = part.colour;
  if (style == Style::Marker) {
    // Marker strokes ~4-7 output pixels wide (texture pixels are canvas pixels).
    double phi = rng.uni(0, kPi), periodPx = rng.uni(7.0, 14.0);
    double c = std::cos(phi), s = std::sin(phi);
    double gapLevel = rng.uni(0.78, 0.9);
    for (int y = 0; y < th; ++y) {
      auto* row = part.texture.ptr<cv::Vec3b>(y);
      for (int x = 0; x < tw; ++x) {
        double across = (x * c + y * s) / periodPx, along = (-x * s + y * c) / periodPx;
        double band = std::floor(across), fr = across - band;
        double shade = 1.0 - 0.06 * (hash01(static_cast<std::int64_t>(band), 7, seed) - 0.5) * 2;
        if (fr < 0.14) shade -= 0.13;  // stroke overlap: darker ink
        shade -= 0.07 * (valueNoise(band * 3.1, along * 0.25, seed + 1) - 0.5);
        double gap = valueNoise(across * 0.7, along * 0.18, seed + 2);
        double white = gap > gapLevel ? std::min(1.0, (gap - gapLevel) * 8.0) * 0.6 : 0.0;
        double b = base[0] * shade, g = base[1] * shade, r = base[2] * shade;
        row[x] = clampColour(b + (paper[0] - b) * white, g + (paper[1] - g) * white, r + (paper[2] - r) * white);
      }
    }
  } else if (style == Style::Flat) {
    // Flat cartoon colour with one cel-shade band on one side of the part.
    double side = rng.sign();
    double cy = 0.5 * (part.local.col(1).minCoeff() + part.local.col(1).maxCoeff());
    double hy = 0.5 * (part.local.col(1).maxCoeff() - part.local.col(1).minCoeff());
    for (int y = 0; y < th; ++y) {
      auto* row = part.texture.ptr<cv::Vec3b>(y);
      double ly = lo.y() + (y + 0.5) / texScale;
      double shade = side * (ly - cy) > 0.45 * hy ? 0.82 : 1.0;
      for (int x = 0; x < tw; ++x) row[x] = scaleColour(base, shade);
    }
  } else {
    // Photo-like: multi-octave noise, a pattern, lighting gradient, grain.
    int pattern = part.pattern >= 0 ? part.pattern : rng.integer(0, 3);
    double freq = rng.uni(0.08, 0.25);  // per unit
    double stripe = rng.uni(4, 10), pa = rng.uni(0, kPi);
    cv::Vec3b second = clampColour(base[0] * rng.uni(0.5, 1.3), base[1] * rng.uni(0.5, 1.3), base[2] * rng.uni(0.5, 1.3));
    double lx = rng.uni(-1, 1), ly2 = rng.uni(-1, 1);
    double ext = std::max(1e-6, maxSide);
    for (int y = 0; y < th; ++y) {
      auto* row = part.texture.ptr<cv::Vec3b>(y);
      double vy = lo.y() + (y + 0.5) / texScale;
      for (int x = 0; x < tw; ++x) {
        double vx = lo.x() + (x + 0.5) / texScale;
        double n = fbm(vx * freq, vy * freq, seed, 4);
        double m = 0;
        if (pattern == 1) m = 0.5 + 0.5 * std::sin((vx * std::cos(pa) + vy * std::sin(pa)) * 2 * kPi / stripe);
        else if (pattern == 2) m = ((static_cast<int>(std::floor(vx / stripe)) + static_cast<int>(std::floor(vy / stripe))) & 1) ? 1.0 : 0.0;
        else if (pattern == 3) m = fbm(vx * freq * 3, vy * freq * 3, seed + 5, 3) > 0.55 ? 1.0 : 0.0;
        double light = 0.85 + 0.3 * ((vx * lx + vy * ly2) / ext);
        double k = (0.7 + 0.6 * n) * light;
        double grain = (hash01(x, y, seed + 9) - 0.5) * 18;
        row[x] = clampColour((base[0] * (1 - m * 0.6) + second[0] * m * 0.6) * k + grain,
                             (base[1] * (1 - m * 0.6) + second[1] * m * 0.6) * k + grain,
                             (base[2] * (1 - m * 0.6) + second[2] * m * 0.6) * k + grain);
      }
    }
  }
  // Faces drawn into the head texture (texture pixel = (local - origin) * scale).
  auto tp = [&](double lx, double ly) {
    return cv::Point(static_cast<int>(std::lround((lx - lo.x()) * texScale * 16)),
                     static_cast<int>(std::lround((ly - lo.y()) * texScale * 16)));
  };
  int ink = style == Style::Marker ? 1 : 1;
  cv::Scalar inkC = cv::Scalar(part.outlineColour[0], part.outlineColour[1], part.outlineColour[2]);
  if (style == Style::Photo) inkC = cv::Scalar(30, 30, 30);
  double R = part.faceRadius;
  if (part.face == 1) {
    // Frame: +x is "up" on the face, y across.
    Vec2 c = part.faceCentre;
    int er = std::max(1, static_cast<int>(R * 0.11 * texScale * 16));
    cv::circle(part.texture, tp(c.x() + 0.12 * R, -0.35 * R), er, inkC, cv::FILLED, cv::LINE_AA, 4);
    cv::circle(part.texture, tp(c.x() + 0.12 * R, 0.35 * R), er, inkC, cv::FILLED, cv::LINE_AA, 4);
    std::vector<cv::Point> mouth;
    for (int i = 0; i <= 10; ++i) {
      double t = -0.35 * R + 0.7 * R * i / 10.0;
      mouth.push_back(tp(c.x() - 0.35 * R - 0.18 * R * (1 - (t * t) / (0.35 * 0.35 * R * R)), t));
    }
    cv::polylines(part.texture, mouth, false, inkC, std::max(1, static_cast<int>(R * 0.07 * texScale)) * ink,
                  cv::LINE_AA, 4);
  } else if (part.face == 2) {
    int er = std::max(1, static_cast<int>(R * 0.16 * texScale * 16));
    cv::circle(part.texture, tp(part.faceCentre.x(), part.faceCentre.y()), er, inkC, cv::FILLED, cv::LINE_AA, 4);
  }
}

// A frame's character layer at canvas (supersampled) resolution.
struct Layer {
  cv::Mat colour;  // CV_8UC3 premultiplied by alpha
  cv::Mat alpha;   // CV_8UC1
  cv::Mat labels;  // CV_8UC1 front-most part index + 1 (0: none), when wanted
};

std::vector<cv::Point> toCanvas(const Eigen::MatrixX2d& local, const Affine& a, int ss, const cv::Point& origin) {
  std::vector<cv::Point> pts(local.rows());
  for (int i = 0; i < local.rows(); ++i) {
    Vec2 q = apply(a, local.row(i).transpose());
    double X = ss * q.x() - 0.5 - origin.x, Y = ss * q.y() - 0.5 - origin.y;
    pts[i] = cv::Point(static_cast<int>(std::lround(X * 16)), static_cast<int>(std::lround(Y * 16)));
  }
  return pts;
}

void compositeOver(cv::Mat colourRoi, cv::Mat alphaRoi, const cv::Mat& src, const cv::Mat& mask) {
  for (int y = 0; y < mask.rows; ++y) {
    const uchar* m = mask.ptr<uchar>(y);
    const cv::Vec3b* s = src.ptr<cv::Vec3b>(y);
    cv::Vec3b* c = colourRoi.ptr<cv::Vec3b>(y);
    uchar* a = alphaRoi.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) {
      int mm = m[x];
      if (mm == 0) continue;
      int im = 255 - mm;
      for (int k = 0; k < 3; ++k) c[x][k] = static_cast<uchar>((c[x][k] * im + s[x][k] * mm + 127) / 255);
      a[x] = static_cast<uchar>((a[x] * im + 255 * mm + 127) / 255);
    }
  }
}

// Draws the parts (already sorted by depth) at canvas scale ss into a layer of
// canvas size. placement: per part, part frame -> image pixels; scalePx:
// output pixels per character unit (for outline widths).
void rasterise(const Character& ch, const std::vector<Affine>& partAffine, double scalePx, int ss, cv::Size canvas,
               Layer& out, bool wantLabels, bool wantColour, double outlineScale = 1.0) {
  if (wantColour) {
    out.colour = cv::Mat::zeros(canvas, CV_8UC3);
    out.alpha = cv::Mat::zeros(canvas, CV_8UC1);
  }
  if (wantLabels) out.labels = cv::Mat::zeros(canvas, CV_8UC1);
  cv::Rect full(0, 0, canvas.width, canvas.height);
  for (std::size_t pi = 0; pi < ch.parts.size(); ++pi) {
    const Part& part = ch.parts[pi];
    const Affine& a = partAffine[pi];
    double ow = part.outlinePx * ss * outlineScale;  // canvas pixels (outlineScale: the camera's zoom)
    // Canvas bounding box.
    double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
    for (int i = 0; i < part.local.rows(); ++i) {
      Vec2 q = apply(a, part.local.row(i).transpose()) * ss;
      x0 = std::min(x0, q.x());
      y0 = std::min(y0, q.y());
      x1 = std::max(x1, q.x());
      y1 = std::max(y1, q.y());
    }
    double pad = ow * (1 + part.outlineVar) + 3;
    cv::Rect roi(static_cast<int>(std::floor(x0 - pad)), static_cast<int>(std::floor(y0 - pad)), 0, 0);
    roi.width = static_cast<int>(std::ceil(x1 + pad)) - roi.x;
    roi.height = static_cast<int>(std::ceil(y1 + pad)) - roi.y;
    cv::Rect clipped = roi & full;
    if (clipped.empty()) continue;
    std::vector<cv::Point> pts = toCanvas(part.local, a, ss, clipped.tl());
    std::vector<std::vector<cv::Point>> polys{pts};
    // Outline segment thicknesses (varying smoothly along the outline).
    int n = static_cast<int>(pts.size());
    std::vector<int> thick(n, 0);
    if (ow > 0) {
      for (int i = 0; i < n; ++i) {
        double v = 1 + part.outlineVar * (valueNoise(i * 0.3, 3.5, part.seed) - 0.5) * 2;
        thick[i] = std::max(1, static_cast<int>(std::lround(ow * v)));
      }
    }
    if (wantColour) {
      cv::Mat mask = cv::Mat::zeros(clipped.size(), CV_8UC1);
      cv::fillPoly(mask, polys, cv::Scalar(255), cv::LINE_AA, 4);
      // Texture warped into the ROI: texture pixel -> local -> image -> canvas.
      Affine texToLocal;
      texToLocal << 1.0 / part.texScale, 0, part.texOrigin.x() + 0.5 / part.texScale, 0, 1.0 / part.texScale,
          part.texOrigin.y() + 0.5 / part.texScale;
      Affine imgToCanvas;
      imgToCanvas << ss, 0, -0.5 - clipped.x, 0, ss, -0.5 - clipped.y;
      Affine m = compose(imgToCanvas, compose(a, texToLocal));
      cv::Mat M = (cv::Mat_<double>(2, 3) << m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2));
      cv::Mat tex;
      cv::warpAffine(part.texture, tex, M, clipped.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      compositeOver(out.colour(clipped), out.alpha(clipped), tex, mask);
      if (ow > 0) {
        cv::Mat stroke = cv::Mat::zeros(clipped.size(), CV_8UC1);
        for (int i = 0; i < n; ++i)
          cv::line(stroke, pts[i], pts[(i + 1) % n], cv::Scalar(255), thick[i], cv::LINE_AA, 4);
        cv::Mat ink(clipped.size(), CV_8UC3, cv::Scalar(part.outlineColour[0], part.outlineColour[1], part.outlineColour[2]));
        compositeOver(out.colour(clipped), out.alpha(clipped), ink, stroke);
      }
    }
    if (wantLabels) {
      cv::Mat lab = out.labels(clipped);
      cv::Scalar id(static_cast<double>(pi + 1));
      cv::fillPoly(lab, polys, id, cv::LINE_8, 4);
      if (ow > 0) {
        for (int i = 0; i < n; ++i) cv::line(lab, pts[i], pts[(i + 1) % n], id, thick[i], cv::LINE_8, 4);
      }
    }
  }
  (void)scalePx;
}

// ---------------------------------------------------------------------------
// 6. Backgrounds and the case.

// The background of a w x h video over ext (video pixels; ext is the video
// itself without a camera, else the area the camera ever sees, containing
// it): the same picture inside the video (up to the blur at its border),
// continued outside (gradient and noise as functions of the position, extra
// shapes in the margin from extraSeed, so rng is drawn exactly as without).
cv::Mat makeBackground(int w, int h, int style, Rng& rng, const cv::Rect& ext, std::uint64_t extraSeed) {
  cv::Mat bg(ext.height, ext.width, CV_8UC3);
  const bool extended = ext != cv::Rect(0, 0, w, h);
  cv::Vec3b c0 = randomColour(rng, Style::Photo), c1 = randomColour(rng, Style::Photo);
  if (style == 0) {
    // Plain: a light or mid colour.
    cv::Vec3b c = rng.chance(0.5) ? clampColour(rng.uni(200, 250), rng.uni(200, 250), rng.uni(200, 250)) : c0;
    bg.setTo(cv::Scalar(c[0], c[1], c[2]));
    return bg;
  }
  double ga = rng.uni(0, 2 * kPi), gc = std::cos(ga), gs = std::sin(ga);
  std::uint64_t ns = rng.g();
  double nf = rng.uni(0.005, 0.03);
  double diag = std::hypot(w, h);
  for (int by = 0; by < ext.height; ++by) {
    auto* row = bg.ptr<cv::Vec3b>(by);
    const int y = by + ext.y;
    for (int bx = 0; bx < ext.width; ++bx) {
      const int x = bx + ext.x;
      double t = 0.5 + ((x - w / 2.0) * gc + (y - h / 2.0) * gs) / diag;
      if (style >= 2) t = 0.35 * t + 0.65 * fbm(x * nf, y * nf, ns, 5);
      row[bx] = clampColour(c0[0] + (c1[0] - c0[0]) * t, c0[1] + (c1[1] - c0[1]) * t, c0[2] + (c1[2] - c0[2]) * t);
    }
  }
  const cv::Point o(-ext.x, -ext.y);  // video pixel -> background pixel
  if (style == 3 && extended) {
    // Shapes in the margin, as dense as inside (the video's own area is
    // restored after: its shapes come from rng below, as without a camera).
    cv::Mat inner = bg(cv::Rect(o.x, o.y, w, h)).clone();
    Rng er(extraSeed);
    double extra = double(ext.area()) / (double(w) * h) - 1;
    int count = static_cast<int>(std::lround(er.integer(12, 40) * extra));
    for (int i = 0; i < count; ++i) {
      cv::Vec3b c = randomColour(er, Style::Photo);
      cv::Scalar col(c[0], c[1], c[2]);
      cv::Point p(er.integer(0, ext.width - 1), er.integer(0, ext.height - 1));
      int sz = er.integer(std::max(4, w / 40), std::max(8, w / 6));
      int t = er.integer(0, 2);
      if (t == 0) cv::circle(bg, p, sz / 2, col, cv::FILLED, cv::LINE_AA);
      else if (t == 1) cv::rectangle(bg, cv::Rect(p.x, p.y, sz, er.integer(4, sz)), col, cv::FILLED, cv::LINE_AA);
      else {
        std::vector<cv::Point> poly;
        int k = er.integer(3, 6);
        for (int j = 0; j < k; ++j) poly.emplace_back(p.x + er.integer(-sz, sz), p.y + er.integer(-sz, sz));
        cv::fillPoly(bg, std::vector<std::vector<cv::Point>>{poly}, col, cv::LINE_AA);
      }
    }
    inner.copyTo(bg(cv::Rect(o.x, o.y, w, h)));
  }
  if (style == 3) {
    int count = rng.integer(12, 40);
    for (int i = 0; i < count; ++i) {
      cv::Vec3b c = randomColour(rng, Style::Photo);
      cv::Scalar col(c[0], c[1], c[2]);
      cv::Point p(rng.integer(0, w - 1), rng.integer(0, h - 1));
      p += o;
      int sz = rng.integer(std::max(4, w / 40), std::max(8, w / 6));
      int t = rng.integer(0, 3);
      if (t == 0) cv::circle(bg, p, sz / 2, col, cv::FILLED, cv::LINE_AA);
      else if (t == 1) cv::rectangle(bg, cv::Rect(p.x, p.y, sz, rng.integer(4, sz)), col, cv::FILLED, cv::LINE_AA);
      else if (t == 2) cv::line(bg, p, cv::Point(rng.integer(0, w - 1), rng.integer(0, h - 1)) + o, col, rng.integer(1, 5), cv::LINE_AA);
      else {
        std::vector<cv::Point> poly;
        int k = rng.integer(3, 6);
        for (int j = 0; j < k; ++j) poly.emplace_back(p.x + rng.integer(-sz, sz), p.y + rng.integer(-sz, sz));
        cv::fillPoly(bg, std::vector<std::vector<cv::Point>>{poly}, col, cv::LINE_AA);
      }
    }
    cv::GaussianBlur(bg, bg, cv::Size(0, 0), rng.uni(0.3, 1.5));
  }
  return bg;
}

cv::Mat makePaper(int w, int h, Rng& rng, cv::Vec3b& paperColour) {
  int base = rng.integer(238, 255);
  paperColour = clampColour(base - rng.integer(0, 10), base - rng.integer(0, 4), base);
  cv::Mat p(h, w, CV_8UC3);
  std::uint64_t s = rng.g();
  double amp = rng.uni(1.5, 4);
  for (int y = 0; y < h; ++y) {
    auto* row = p.ptr<cv::Vec3b>(y);
    for (int x = 0; x < w; ++x) {
      double g = (fbm(x * 0.05, y * 0.05, s, 3) - 0.5) * amp + (hash01(x, y, s + 3) - 0.5) * 3;
      row[x] = clampColour(paperColour[0] + g, paperColour[1] + g, paperColour[2] + g);
    }
  }
  return p;
}

// Union of the part polygons over poses, in image coordinates of a placement.
void polygonBounds(const Character& ch, const Placement& pl, const Pose& pose, double& x0, double& y0, double& x1,
                   double& y1) {
  Posed ps = posePoints(ch, pl, pose);
  for (std::size_t pi = 0; pi < ch.parts.size(); ++pi) {
    for (int i = 0; i < ch.parts[pi].local.rows(); ++i) {
      Vec2 q = apply(ps.partAffine[pi], ch.parts[pi].local.row(i).transpose());
      x0 = std::min(x0, q.x());
      y0 = std::min(y0, q.y());
      x1 = std::max(x1, q.x());
      y1 = std::max(y1, q.y());
    }
  }
}

void finishTextures(Character& ch, double texScale, double pxPerUnit, std::uint64_t seed, const cv::Vec3b& paper) {
  Rng rng(seed);
  for (Part& p : ch.parts) {
    p.seed = rng.g();
    makeTexture(p, ch.style, texScale, p.outlinePx / pxPerUnit, p.seed, paper);
  }
}

Layer downsample(const Layer& l, int ss, cv::Size size) {
  Layer d;
  if (ss == 1) return l;
  cv::resize(l.colour, d.colour, size, 0, 0, cv::INTER_AREA);
  cv::resize(l.alpha, d.alpha, size, 0, 0, cv::INTER_AREA);
  return d;
}

cv::Mat sampleLabels(const cv::Mat& canvasLabels, int ss, cv::Size size) {
  cv::Mat out(size, CV_8UC1);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      out.at<uchar>(y, x) = canvasLabels.at<uchar>(std::min(canvasLabels.rows - 1, y * ss + ss / 2),
                                                   std::min(canvasLabels.cols - 1, x * ss + ss / 2));
  return out;
}

}  // namespace

// The internal scene of a case.
struct SynthScene {
  Character sketchChar, videoChar;
  Placement sketchPlace, videoPlace;
  Pose sketchPose;
  MotionParams motion;
  cv::Mat background;  // CV_8UC3, video size (or the area a camera sees: bgRect)
  cv::Rect bgRect;     // video pixels covered by background (origin at its tl)
  std::uint64_t noiseSeed = 0;
  int ss = 2;
  double videoPxPerUnit = 1;
};

std::string synthKindName(SynthKind kind) {
  switch (kind) {
    case SynthKind::Biped: return "biped";
    case SynthKind::Quadruped: return "quadruped";
    case SynthKind::Inanimate: return "inanimate";
  }
  return "biped";
}

SynthKind parseSynthKind(const std::string& name) {
  if (name == "biped") return SynthKind::Biped;
  if (name == "quadruped") return SynthKind::Quadruped;
  if (name == "inanimate") return SynthKind::Inanimate;
  throw std::invalid_argument("unknown kind '" + name + "' (expected biped, quadruped or inanimate)");
}

std::string synthCameraName(SynthCamera camera) {
  switch (camera) {
    case SynthCamera::None: return "none";
    case SynthCamera::Pan: return "pan";
    case SynthCamera::PanZoom: return "panzoom";
  }
  return "none";
}

SynthCamera parseSynthCamera(const std::string& name) {
  if (name == "none") return SynthCamera::None;
  if (name == "pan") return SynthCamera::Pan;
  if (name == "panzoom") return SynthCamera::PanZoom;
  throw std::invalid_argument("unknown camera '" + name + "' (expected none, pan or panzoom)");
}

namespace {
Affine cameraAt(SynthCamera camera, int w, int h, double fps, double frame) {
  Affine C = Affine::Zero();
  C(0, 0) = C(1, 1) = 1;
  if (camera == SynthCamera::None || frame == 0) return C;
  const double t = frame / fps, k = std::min(w, h) / 256.0;
  Vec2 d(k * (15 * std::sin(2 * kPi * t / 3) + 7.5 * t), k * 6 * std::sin(2 * kPi * t / 2.1));
  double sc = 1, ang = 0;
  if (camera == SynthCamera::PanZoom) {
    sc = 1 + 0.1 * std::sin(2 * kPi * t / 4);
    ang = 5 * kPi / 180 * std::sin(2 * kPi * t / 3.3);
  }
  Eigen::Matrix2d M = sc * rot(ang);
  Vec2 c(w / 2.0, h / 2.0);
  C.leftCols<2>() = M;
  C.col(2) = c - M * c + d;
  return C;
}
bool isIdentity(const Affine& C) {
  return C(0, 0) == 1 && C(1, 1) == 1 && C(0, 1) == 0 && C(1, 0) == 0 && C(0, 2) == 0 && C(1, 2) == 0;
}
// Sub-frame times of a frame (motion blur: a shutter spanning 60% of a frame).
std::vector<double> frameTimes(bool blur, int frame) {
  if (!blur) return {static_cast<double>(frame)};
  return {frame - 0.24, frame - 0.12, static_cast<double>(frame), frame + 0.12, frame + 0.24};
}
}  // namespace

Eigen::Matrix<double, 2, 3> synthCameraAt(const SynthCase& c, double frame) {
  return cameraAt(c.camera, c.width, c.height, c.fps, frame);
}

std::string synthMotionName(SynthMotion m) {
  switch (m) {
    case SynthMotion::Walk: return "walk";
    case SynthMotion::Trot: return "trot";
    case SynthMotion::Wave: return "wave";
    case SynthMotion::Jump: return "jump";
    case SynthMotion::Sway: return "sway";
  }
  return "walk";
}

double boneLengthRatioDifference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size() || a.empty()) throw std::invalid_argument("bone length lists differ in size");
  double sa = 0, sb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sa += a[i];
    sb += b[i];
  }
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs((a[i] / sa) / (b[i] / sb) - 1.0));
  return worst;
}

namespace {

Character buildCharacter(SynthKind kind, const std::string& variant, Rng& rng, Style style) {
  switch (kind) {
    case SynthKind::Biped: return buildBiped(rng, style);
    case SynthKind::Quadruped: return buildQuadruped(rng, style);
    case SynthKind::Inanimate: return buildInanimate(rng, style, variant);
  }
  return buildBiped(rng, style);
}

Skeleton toSkeleton(const Rig& rig, const Eigen::MatrixX2d& joints, int w, int h) {
  Skeleton s;
  s.names = rig.names;
  s.joints = joints;
  s.bones = rig.bones();
  s.imageWidth = w;
  s.imageHeight = h;
  return s;
}

}  // namespace

namespace {
cv::Mat coverageAndLabels(const SynthCase& c, int frame, cv::Mat* labels, bool wantCoverage, const Affine& camera);
}  // namespace

namespace {

// makeSynthCase's phases, in the order they draw from the case's random
// numbers (the order is part of the output: the same seed, the same case).
class CaseBuilder {
 public:
  explicit CaseBuilder(const SynthOptions& opt)
      : opt_(opt), rng_(mix64(opt.seed) ^ (static_cast<std::uint64_t>(opt.kind) + 1) * 0x2545F4914F6CDD1Dull),
        scene_(std::make_shared<SynthScene>()), ss_(opt.supersample) {
    c_.options = opt;
    c_.kind = opt.kind;
    scene_->ss = opt.supersample;
  }

  SynthCase build() {
    chooseVariantAndMotion();
    drawVideoParameters();
    buildCharacters();
    drawMotion();
    placeVideoCharacter();
    placeSketchCharacter();
    makeTexturesAndBackground();
    drawSketch();
    c_.scene = scene_;
    renderVideoTruth();
    driveSketchByTruth();
    return std::move(c_);
  }

 private:
  // The inanimate variant and the motion (drawn, or as given: it must suit the kind).
  void chooseVariantAndMotion() {
    if (opt_.kind == SynthKind::Biped) c_.variant = "biped";
    else if (opt_.kind == SynthKind::Quadruped) c_.variant = "quadruped";
    else {
      static const char* vs[3] = {"lamp", "tree", "plant"};
      std::string v = vs[rng_.integer(0, 2)];
      if (opt_.inanimateVariant) v = *opt_.inanimateVariant;
      c_.variant = v;
    }
    std::vector<SynthMotion> allowed;
    if (opt_.kind == SynthKind::Biped) allowed = {SynthMotion::Walk, SynthMotion::Wave, SynthMotion::Jump, SynthMotion::Sway};
    else if (opt_.kind == SynthKind::Quadruped) allowed = {SynthMotion::Trot, SynthMotion::Walk, SynthMotion::Jump, SynthMotion::Sway};
    else if (c_.variant == "lamp") allowed = {SynthMotion::Sway, SynthMotion::Jump};
    else allowed = {SynthMotion::Sway};
    c_.motion = allowed[rng_.integer(0, static_cast<int>(allowed.size()) - 1)];
    if (opt_.motion) {
      if (std::find(allowed.begin(), allowed.end(), *opt_.motion) == allowed.end())
        throw std::invalid_argument("motion '" + synthMotionName(*opt_.motion) + "' does not suit " + c_.variant);
      c_.motion = *opt_.motion;
    }
  }

  // Video size, length, background, noise, blur, the sketch's transparency
  // and which way the characters face.
  void drawVideoParameters() {
    c_.frames = opt_.frames.value_or(rng_.integer(24, 120));
    c_.fps = opt_.fps.value_or(static_cast<double>(rng_.integer(10, 30)));
    int side = rng_.integer(128, 360) * 2;
    double aspect = rng_.uni(0.75, 1.34);
    vw_ = opt_.videoWidth.value_or(std::clamp(static_cast<int>(std::lround(side * std::sqrt(aspect) / 2)) * 2, 256, 720));
    vh_ = opt_.videoHeight.value_or(std::clamp(static_cast<int>(std::lround(side / std::sqrt(aspect) / 2)) * 2, 256, 720));
    c_.width = vw_;
    c_.height = vh_;
    c_.background = opt_.background.value_or(rng_.integer(0, 3));
    c_.noiseSigma = opt_.noiseSigma.value_or(rng_.uni(0.0, 4.0));
    c_.motionBlur = opt_.motionBlur.value_or(rng_.chance(0.5));
    c_.sketchTransparent = opt_.transparentSketch.value_or(rng_.chance(0.25));
    c_.camera = opt_.camera;
    mirror_ = (opt_.kind == SynthKind::Biped || c_.variant == "tree" || c_.variant == "plant") ? 1.0 : rng_.sign();
  }

  // Characters: the sketch (marker drawing) and the video one (flat or
  // photo), same topology, proportions at least 15% apart.
  void buildCharacters() {
    std::uint64_t sketchSeed = rng_.g(), videoSeed = rng_.g();
    Rng srng(sketchSeed);
    sk_ = buildCharacter(opt_.kind, c_.variant, srng, Style::Marker);
    Style vstyle = rng_.chance(0.5) ? Style::Flat : Style::Photo;
    Rng vrng(videoSeed);
    for (int attempt = 0; attempt < 100; ++attempt) {
      vc_ = buildCharacter(opt_.kind, c_.variant, vrng, vstyle);
      if (boneLengthRatioDifference(sk_.rig.boneLengths(), vc_.rig.boneLengths()) >= 0.15) break;
    }
    if (boneLengthRatioDifference(sk_.rig.boneLengths(), vc_.rig.boneLengths()) < 0.15) {
      // Very unlikely: lengthen the video character's last bone until it holds.
      while (boneLengthRatioDifference(sk_.rig.boneLengths(), vc_.rig.boneLengths()) < 0.15) vc_.rig.length.back() *= 1.1;
    }
    wobbleOutlines(sk_, srng, sk_.charHeight * 0.006);
    sortParts(sk_);
    sortParts(vc_);
  }

  // The motion's parameters: cycles, amplitude, travel, drift, scaling, roll.
  void drawMotion() {
    MotionParams& mp = scene_->motion;
    mp.motion = c_.motion;
    mp.frames = c_.frames;
    mp.variant = c_.variant;
    double seconds = c_.frames / c_.fps;
    double hz = c_.motion == SynthMotion::Jump ? rng_.uni(0.5, 1.0) : rng_.uni(0.6, 1.4);
    mp.cycles = std::clamp(seconds * hz, 1.0, 4.0);
    mp.amp = rng_.uni(0.8, 1.2);
    mp.phase = c_.motion == SynthMotion::Jump ? 0.0 : rng_.uni(0, 2 * kPi);
    double H = vc_.charHeight;
    bool travels = c_.motion == SynthMotion::Walk || c_.motion == SynthMotion::Trot;
    double dirx = rng_.sign();
    if (opt_.kind != SynthKind::Biped) dirx = mirror_;  // walk the way the character faces
    mp.travel = travels ? dirx * rng_.uni(0.25, 0.7) * H : rng_.uni(-0.12, 0.12) * H;
    if (c_.motion == SynthMotion::Jump && opt_.kind != SynthKind::Biped) mp.travel = dirx * rng_.uni(0.1, 0.4) * H;
    mp.drift = rng_.uni(-0.08, 0.08) * H;
    if (rng_.chance(0.5)) {
      mp.scaleFrom = 1.0;
      mp.scaleTo = rng_.uni(0.8, 1.25);
    }
    mp.rot0 = rng_.uni(-0.08, 0.08);
    mp.rotAmp = rng_.uni(0.0, 0.16);
    mp.rotCycles = rng_.uni(0.3, 1.2);
  }

  // The video character fitted to the video: the union of all frames'
  // polygons inside the frame.
  void placeVideoCharacter() {
    const MotionParams& mp = scene_->motion;
    poses_.resize(c_.frames);
    for (int f = 0; f < c_.frames; ++f) poses_[f] = motionPose(vc_, mp, f);
    Placement unit;
    unit.mirror = mirror_;
    double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
    for (int f = 0; f < c_.frames; ++f) polygonBounds(vc_, unit, poses_[f], x0, y0, x1, y1);
    double fill = rng_.uni(0.72, 0.92);
    double margin = 6;
    vp_.mirror = mirror_;
    vp_.k = fill * std::min((vw_ - 2 * margin) / (x1 - x0), (vh_ - 2 * margin) / (y1 - y0));
    Vec2 centre(vw_ / 2.0 + rng_.uni(-0.5, 0.5) * ((vw_ - 2 * margin) - vp_.k * (x1 - x0)),
                vh_ / 2.0 + rng_.uni(-0.5, 0.5) * ((vh_ - 2 * margin) - vp_.k * (y1 - y0)));
    vp_.c = centre - vp_.k * Vec2((x0 + x1) / 2, (y0 + y1) / 2);
    scene_->videoPlace = vp_;
    maxScale_ = std::max(mp.scaleFrom, mp.scaleTo);
    scene_->videoPxPerUnit = vp_.k;
  }

  // The sketch's size and the character's place on it, in its rest pose.
  void placeSketchCharacter() {
    sp_.local = sk_.rig.rest;
    Placement su;
    su.mirror = mirror_;
    double sx0 = 1e18, sy0 = 1e18, sx1 = -1e18, sy1 = -1e18;
    polygonBounds(sk_, su, sp_, sx0, sy0, sx1, sy1);
    int sside = opt_.sketchSide.value_or(rng_.integer(160, 400) * 2);
    double sfill = rng_.uni(0.7, 0.88);
    double bw = sx1 - sx0, bh = sy1 - sy0;
    spl_.mirror = mirror_;
    spl_.k = sfill * sside / std::max(bw, bh);
    double smargin = (1 - sfill) * sside / 2;
    sw_ = std::clamp(static_cast<int>(std::lround(bw * spl_.k + 2 * smargin)), 64, sside);
    sh_ = std::clamp(static_cast<int>(std::lround(bh * spl_.k + 2 * smargin)), 64, sside);
    spl_.k = std::min(spl_.k, std::min((sw_ - 8) / bw, (sh_ - 8) / bh));
    spl_.c = Vec2(sw_ / 2.0, sh_ / 2.0) - spl_.k * Vec2((sx0 + sx1) / 2, (sy0 + sy1) / 2);
    scene_->sketchPlace = spl_;
    scene_->sketchPose = sp_;
  }

  // Textures at the density they are drawn with, the paper, and the
  // background over what the camera ever sees (the image corners taken back
  // to the world through C^-1 at every sub-frame time).
  void makeTexturesAndBackground() {
    cv::Vec3b paper;
    paperImg_ = makePaper(sw_, sh_, rng_, paper);
    finishTextures(sk_, spl_.k * ss_, spl_.k, rng_.g(), paper);
    finishTextures(vc_, vp_.k * maxScale_ * ss_, vp_.k, rng_.g(), paper);
    scene_->sketchChar = sk_;
    scene_->videoChar = vc_;
    cv::Rect bgRect(0, 0, vw_, vh_);
    for (int f = 0; c_.camera != SynthCamera::None && f < c_.frames; ++f) {
      for (double t : frameTimes(true, f)) {
        Affine C = cameraAt(c_.camera, vw_, vh_, c_.fps, t);
        Eigen::Matrix2d Mi = C.leftCols<2>().inverse();
        for (Vec2 q : {Vec2(0, 0), Vec2(vw_, 0), Vec2(0, vh_), Vec2(vw_, vh_)}) {
          Vec2 p = Mi * (q - C.col(2));
          cv::Rect r(static_cast<int>(std::floor(p.x())) - 3, static_cast<int>(std::floor(p.y())) - 3, 6, 6);
          bgRect |= r;
        }
      }
    }
    scene_->bgRect = bgRect;
    scene_->background = makeBackground(vw_, vh_, c_.background, rng_, bgRect, mix64(opt_.seed ^ 0x5EEDCA3E7Aull));
    scene_->noiseSeed = rng_.g();
  }

  // The sketch image (over the paper, or transparent), its mask and skeleton.
  void drawSketch() {
    Posed ps = posePoints(sk_, spl_, sp_);
    Layer canvas;
    rasterise(sk_, ps.partAffine, spl_.k, ss_, cv::Size(sw_ * ss_, sh_ * ss_), canvas, false, true);
    Layer l = downsample(canvas, ss_, cv::Size(sw_, sh_));
    c_.sketch.create(sh_, sw_, CV_8UC4);
    for (int y = 0; y < sh_; ++y)
      for (int x = 0; x < sw_; ++x) {
        cv::Vec3b col = l.colour.at<cv::Vec3b>(y, x);
        int a = l.alpha.at<uchar>(y, x);
        cv::Vec4b& o = c_.sketch.at<cv::Vec4b>(y, x);
        if (c_.sketchTransparent) {
          for (int k = 0; k < 3; ++k) o[k] = a == 0 ? 0 : static_cast<uchar>(std::min(255, (col[k] * 255 + a / 2) / a));
          o[3] = static_cast<uchar>(a);
        } else {
          cv::Vec3b p = paperImg_.at<cv::Vec3b>(y, x);
          for (int k = 0; k < 3; ++k) o[k] = static_cast<uchar>(std::min(255, col[k] + (p[k] * (255 - a) + 127) / 255));
          o[3] = 255;
        }
      }
    // Every visible pixel, soft edges included: the convention of the
    // sketch segmentation (the renderer keeps the alpha, so the mesh covers
    // all of it) and of masks made from a sketch's alpha.
    cv::threshold(l.alpha, c_.sketchMask, 0, 255, cv::THRESH_BINARY);
    Eigen::MatrixX2d J(sk_.rig.count(), 2);
    for (int j = 0; j < sk_.rig.count(); ++j) J.row(j) = ps.joints[j].transpose();
    c_.sketchSkeleton = toSkeleton(sk_.rig, J, sw_, sh_);
  }

  // Video truth: joints per frame through the camera, visibility from the
  // part labels in the world (the camera does not change what covers
  // what), the camera path, and frame 0's masks.
  void renderVideoTruth() {
    c_.tracks.width = vw_;
    c_.tracks.height = vh_;
    c_.tracks.fps = c_.fps;
    c_.tracks.joints = vc_.rig.names;
    const int nj = vc_.rig.count();
    for (int f = 0; f < c_.frames; ++f) {
      cv::Mat labels;
      cv::Mat cov = coverageAndLabels(c_, f, &labels, f == 0, cameraAt(SynthCamera::None, vw_, vh_, c_.fps, 0));
      Posed ps = posePoints(vc_, vp_, poses_[f]);
      Eigen::MatrixX2d P(nj, 2);
      std::vector<bool> vis(nj, true);
      const Affine C = cameraAt(c_.camera, vw_, vh_, c_.fps, f);
      c_.cameraPath.push_back(C);
      for (int j = 0; j < nj; ++j) {
        P.row(j) = apply(C, ps.joints[j]).transpose();
        int px = static_cast<int>(std::floor(ps.joints[j].x())), py = static_cast<int>(std::floor(ps.joints[j].y()));
        if (px < 0 || py < 0 || px >= vw_ || py >= vh_) {
          vis[j] = false;
          continue;
        }
        int lab = labels.at<uchar>(py, px);
        if (lab == 0) continue;
        const Part& top = vc_.parts[lab - 1];
        vis[j] = std::find(top.owns.begin(), top.owns.end(), j) != top.owns.end();
      }
      c_.tracks.positions.push_back(P);
      c_.tracks.visible.push_back(vis);
      if (f == 0) {
        cv::threshold(cov, c_.frameMask, 127, 255, cv::THRESH_BINARY);
        // The cut-out: every pixel the character touches in the frame as
        // rendered (over the shutter when blurred).
        cv::Mat seen;
        renderSynthFrame(c_, 0, &seen);
        cv::threshold(seen, c_.frameCutout, 0, 255, cv::THRESH_BINARY);
      }
    }
    c_.videoSkeleton = toSkeleton(vc_.rig, c_.tracks.positions[0], vw_, vh_);
  }

  // Bone lengths, and the sketch driven by the true motion: every bone turns
  // by its video bone's angle, the root moves by the video root's
  // displacement times the size ratio.
  void driveSketchByTruth() {
    Eigen::MatrixX2i bones = vc_.rig.bones();
    for (int b = 0; b < bones.rows(); ++b) {
      c_.sketchBoneLengths.push_back((c_.sketchSkeleton.joints.row(bones(b, 1)) - c_.sketchSkeleton.joints.row(bones(b, 0))).norm());
      c_.videoBoneLengths.push_back((c_.videoSkeleton.joints.row(bones(b, 1)) - c_.videoSkeleton.joints.row(bones(b, 0))).norm());
    }
    c_.boneRatioDifference = boneLengthRatioDifference(c_.sketchBoneLengths, c_.videoBoneLengths);
    const Rig& rig = sk_.rig;
    const int nj = vc_.rig.count();
    double sizeRatio = spl_.k / vp_.k;
    const Eigen::MatrixX2d& V0 = c_.tracks.positions[0];
    for (int f = 0; f < c_.frames; ++f) {
      const Eigen::MatrixX2d& V = c_.tracks.positions[f];
      Eigen::MatrixX2d S(nj, 2);
      double sc = poses_[f].scale / poses_[0].scale;
      for (int j : rig.order) {
        int p = rig.parent[j];
        if (p < 0) {
          S.row(j) = c_.sketchSkeleton.joints.row(j) + sizeRatio * (V.row(j) - V0.row(j));
          continue;
        }
        Eigen::Vector2d v0 = (V0.row(j) - V0.row(p)).transpose(), v1 = (V.row(j) - V.row(p)).transpose();
        double ang = std::atan2(v0.x() * v1.y() - v0.y() * v1.x(), v0.dot(v1));
        Eigen::Vector2d s0 = (c_.sketchSkeleton.joints.row(j) - c_.sketchSkeleton.joints.row(p)).transpose();
        S.row(j) = S.row(p) + (sc * rot(ang) * s0).transpose();
      }
      c_.sketchPoses.push_back(S);
    }
  }

  const SynthOptions& opt_;
  Rng rng_;
  SynthCase c_;
  std::shared_ptr<SynthScene> scene_;
  const int ss_;
  double mirror_ = 1;
  int vw_ = 0, vh_ = 0;      // video size
  int sw_ = 0, sh_ = 0;      // sketch size
  Character sk_, vc_;        // the sketch's and the video's characters
  std::vector<Pose> poses_;  // the video character per frame
  Placement vp_, spl_;       // the video's and the sketch's placements
  Pose sp_;                  // the sketch's (rest) pose
  double maxScale_ = 1;      // the video character's largest scale
  cv::Mat paperImg_;         // the sketch's paper
};

}  // namespace

void SynthOptions::check() const {
  const auto size = [](const std::optional<int>& v, const char* field) {
    if (v && (*v < 64 || *v > 2048)) throwBadOption("SynthOptions", field, *v, "in 64..2048");
  };
  size(videoWidth, "videoWidth");
  size(videoHeight, "videoHeight");
  size(sketchSide, "sketchSide");
  if (frames && (*frames < 2 || *frames > 10000)) throwBadOption("SynthOptions", "frames", *frames, "in 2..10000");
  if (fps && !(*fps > 0 && *fps <= 240)) throwBadOption("SynthOptions", "fps", *fps, "in (0, 240]");
  if (supersample < 1 || supersample > 4) throwBadOption("SynthOptions", "supersample", supersample, "in 1..4");
  if (background && (*background < 0 || *background > 3)) throwBadOption("SynthOptions", "background", *background, "in 0..3");
  if (noiseSigma && !(*noiseSigma >= 0 && *noiseSigma <= 64)) throwBadOption("SynthOptions", "noiseSigma", *noiseSigma, "in [0, 64]");
  if (inanimateVariant && *inanimateVariant != "lamp" && *inanimateVariant != "tree" && *inanimateVariant != "plant")
    throw std::invalid_argument("SynthOptions::inanimateVariant must be lamp, tree or plant (got '" + *inanimateVariant + "')");
}

SynthCase makeSynthCase(const SynthOptions& opt) {
  opt.check();
  return CaseBuilder(opt).build();
}
namespace {
// Coverage (when wanted) and labels of the video character on a frame.
cv::Mat coverageAndLabels(const SynthCase& c, int frame, cv::Mat* labels, bool wantCoverage, const Affine& camera) {
  if (!c.scene) throw std::invalid_argument("synth case has no scene");
  const SynthScene& s = *c.scene;
  Pose pose = motionPose(s.videoChar, s.motion, frame);
  Posed ps = posePoints(s.videoChar, s.videoPlace, pose);
  const bool moved = !isIdentity(camera);
  if (moved)
    for (Affine& a : ps.partAffine) a = compose(camera, a);
  Layer canvas;
  rasterise(s.videoChar, ps.partAffine, s.videoPxPerUnit, s.ss, cv::Size(c.width * s.ss, c.height * s.ss), canvas,
            labels != nullptr, wantCoverage, moved ? std::sqrt(std::abs(camera.leftCols<2>().determinant())) : 1.0);
  if (labels) *labels = sampleLabels(canvas.labels, s.ss, cv::Size(c.width, c.height));
  if (!wantCoverage) return {};
  return downsample(canvas, s.ss, cv::Size(c.width, c.height)).alpha;
}
}  // namespace

cv::Mat renderSynthCoverage(const SynthCase& c, int frame, cv::Mat* labels) {
  if (frame < 0 || frame >= c.frames) throw std::invalid_argument("frame out of range");
  return coverageAndLabels(c, frame, labels, true, synthCameraAt(c, frame));
}

cv::Mat renderSynthFrame(const SynthCase& c, int frame, cv::Mat* coverage) {
  if (!c.scene) throw std::invalid_argument("synth case has no scene");
  if (frame < 0 || frame >= c.frames) throw std::invalid_argument("frame out of range");
  const SynthScene& s = *c.scene;
  cv::Size canvasSize(c.width * s.ss, c.height * s.ss);
  // Sub-frame times for motion blur (shutter spanning 60% of a frame).
  std::vector<double> times = frameTimes(c.motionBlur, frame);
  cv::Mat accC = cv::Mat::zeros(c.height, c.width, CV_32FC3), accA = cv::Mat::zeros(c.height, c.width, CV_32FC1);
  // With a camera the background moves too: accB sums background x (1 - alpha)
  // over the sub-frame times.
  const bool camera = c.camera != SynthCamera::None;
  cv::Mat accB;
  if (camera) accB = cv::Mat::zeros(c.height, c.width, CV_32FC3);
  // Blurred frames average 5 renders without supersampling (the average
  // smooths the edges already); sharp frames are supersampled.
  int ss = c.motionBlur ? 1 : s.ss;
  if (c.motionBlur) canvasSize = cv::Size(c.width, c.height);
  for (double t : times) {
    Pose pose = motionPose(s.videoChar, s.motion, t);
    Posed ps = posePoints(s.videoChar, s.videoPlace, pose);
    const Affine C = synthCameraAt(c, t);
    const bool moved = !isIdentity(C);
    if (moved)
      for (Affine& a : ps.partAffine) a = compose(C, a);
    Layer canvas;
    rasterise(s.videoChar, ps.partAffine, s.videoPxPerUnit, ss, canvasSize, canvas, false, true,
              moved ? std::sqrt(std::abs(C.leftCols<2>().determinant())) : 1.0);
    Layer l = downsample(canvas, ss, cv::Size(c.width, c.height));
    cv::Mat fc, fa;
    l.colour.convertTo(fc, CV_32FC3);
    l.alpha.convertTo(fa, CV_32FC1);
    accC += fc;
    accA += fa;
    if (camera) {
      // The background seen through C (OpenCV's pixel centres are at integer
      // positions, ours at +0.5): image u = A (q + o + 0.5) + d - 0.5 for
      // background pixel q, o = the background's origin in the world.
      cv::Mat view;
      const cv::Rect& r = s.bgRect;
      if (!moved) {
        view = s.background(cv::Rect(-r.x, -r.y, c.width, c.height));
      } else {
        Eigen::Vector2d o(r.x + 0.5, r.y + 0.5);
        Eigen::Vector2d tt = C.leftCols<2>() * o + C.col(2) - Eigen::Vector2d(0.5, 0.5);
        cv::Mat M = (cv::Mat_<double>(2, 3) << C(0, 0), C(0, 1), tt.x(), C(1, 0), C(1, 1), tt.y());
        cv::warpAffine(s.background, view, M, cv::Size(c.width, c.height), cv::INTER_CUBIC, cv::BORDER_REFLECT);
      }
      cv::Mat vb;
      view.convertTo(vb, CV_32FC3);
      cv::Mat w1;
      cv::Mat one(fa.size(), CV_32FC1, cv::Scalar(1.0));
      cv::subtract(one, fa * (1.0 / 255.0), w1);
      cv::Mat w3;
      cv::merge(std::vector<cv::Mat>{w1, w1, w1}, w3);
      accB += vb.mul(w3);
    }
  }
  double inv = 1.0 / times.size();
  cv::Mat out(c.height, c.width, CV_8UC4);
  Rng noise(mix64(s.noiseSeed + static_cast<std::uint64_t>(frame)));
  for (int y = 0; y < c.height; ++y) {
    const auto* bg = camera ? nullptr : s.background.ptr<cv::Vec3b>(y);
    const auto* cc = accC.ptr<cv::Vec3f>(y);
    const float* aa = accA.ptr<float>(y);
    auto* o = out.ptr<cv::Vec4b>(y);
    for (int x = 0; x < c.width; ++x) {
      double a = aa[x] * inv / 255.0;
      for (int k = 0; k < 3; ++k) {
        double v = camera ? (accB.at<cv::Vec3f>(y, x)[k] + cc[x][k]) * inv : bg[x][k] * (1 - a) + cc[x][k] * inv;
        if (c.noiseSigma > 0) {
          // Approximately normal camera noise: sum of four 16-bit uniforms
          // from one draw (Irwin-Hall, variance 1/3 before scaling).
          std::uint64_t r = noise.g();
          double sum = static_cast<double>((r & 0xFFFF) + ((r >> 16) & 0xFFFF) + ((r >> 32) & 0xFFFF) + (r >> 48)) / 65535.0;
          v += c.noiseSigma * (sum - 2.0) * 1.7320508075688772;
        }
        o[x][k] = static_cast<uchar>(std::clamp(std::lround(v), 0L, 255L));
      }
      o[x][3] = 255;
    }
  }
  if (coverage) accA.convertTo(*coverage, CV_8UC1, inv);
  return out;
}

std::vector<cv::Mat> renderSynthFramesBgr(const SynthCase& c, int step) {
  if (step < 1) throw std::invalid_argument("frame step must be >= 1");
  std::vector<cv::Mat> frames;
  for (int f = 0; f < c.frames; f += step) {
    cv::Mat bgr;
    cv::cvtColor(renderSynthFrame(c, f), bgr, cv::COLOR_BGRA2BGR);
    frames.push_back(bgr);
  }
  return frames;
}

std::vector<std::vector<int>> synthPartOwners(const SynthCase& c) {
  if (!c.scene) throw std::invalid_argument("synth case has no scene");
  std::vector<std::vector<int>> owners;
  for (const Part& p : c.scene->videoChar.parts) owners.push_back(p.owns);
  return owners;
}

std::string synthCaseJson(const SynthCase& c) {
  using nlohmann::json;
  json j;
  j["seed"] = c.options.seed;
  j["kind"] = synthKindName(c.kind);
  j["variant"] = c.variant;
  j["motion"] = synthMotionName(c.motion);
  j["video"] = {{"width", c.width}, {"height", c.height}, {"fps", c.fps}, {"frames", c.frames}};
  j["sketch"] = {{"width", c.sketch.cols}, {"height", c.sketch.rows}, {"transparent", c.sketchTransparent}};
  j["background"] = c.background;
  if (c.camera != SynthCamera::None) j["camera"] = synthCameraName(c.camera);
  j["noise_sigma"] = c.noiseSigma;
  j["motion_blur"] = c.motionBlur;
  j["supersample"] = c.options.supersample;
  j["bone_ratio_difference"] = c.boneRatioDifference;
  j["sketch_bone_lengths"] = c.sketchBoneLengths;
  j["video_bone_lengths"] = c.videoBoneLengths;
  if (c.scene) {
    const MotionParams& m = c.scene->motion;
    j["motion_params"] = {{"cycles", m.cycles}, {"amplitude", m.amp},   {"travel", m.travel},
                          {"drift", m.drift},   {"scale_from", m.scaleFrom}, {"scale_to", m.scaleTo},
                          {"rotation0", m.rot0}, {"rotation_amplitude", m.rotAmp}, {"mirror", c.scene->videoPlace.mirror}};
  }
  j["joints"] = c.tracks.joints;
  json poses = json::array();
  for (const auto& P : c.sketchPoses) {
    json fr = json::array();
    for (int i = 0; i < P.rows(); ++i) fr.push_back({P(i, 0), P(i, 1)});
    poses.push_back(fr);
  }
  j["sketch_poses"] = poses;
  return j.dump(1) + "\n";
}

cv::Mat drawSkeletonOverlay(const cv::Mat& image, const Eigen::MatrixX2d& joints, const Eigen::MatrixX2i& bones,
                            const std::vector<bool>& visible, const cv::Scalar& colour) {
  cv::Mat out;
  if (image.channels() == 4) {
    // Composite over white so transparent drawings stay readable.
    out.create(image.size(), CV_8UC3);
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        cv::Vec4b p = image.at<cv::Vec4b>(y, x);
        int a = p[3];
        out.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>((p[0] * a + 255 * (255 - a)) / 255),
                                            static_cast<uchar>((p[1] * a + 255 * (255 - a)) / 255),
                                            static_cast<uchar>((p[2] * a + 255 * (255 - a)) / 255));
      }
  } else if (image.channels() == 1) {
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  } else {
    out = image.clone();
  }
  double sz = std::max(2.0, std::max(image.cols, image.rows) / 160.0);
  auto pt = [&](int j) {
    return cv::Point(static_cast<int>(std::lround((joints(j, 0) - 0.5) * 16)),
                     static_cast<int>(std::lround((joints(j, 1) - 0.5) * 16)));
  };
  for (int b = 0; b < bones.rows(); ++b)
    cv::line(out, pt(bones(b, 0)), pt(bones(b, 1)), colour, std::max(1, static_cast<int>(sz * 0.6)), cv::LINE_AA, 4);
  for (int j = 0; j < joints.rows(); ++j) {
    bool vis = visible.empty() || visible[j];
    if (vis) {
      cv::circle(out, pt(j), static_cast<int>(sz * 16), cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA, 4);
      cv::circle(out, pt(j), static_cast<int>(sz * 0.7 * 16), colour, cv::FILLED, cv::LINE_AA, 4);
    } else {
      cv::Point p = pt(j);
      int h = static_cast<int>(sz * 1.3 * 16);
      cv::rectangle(out, p - cv::Point(h, h), p + cv::Point(h, h), cv::Scalar(0, 0, 255),
                    std::max(1, static_cast<int>(sz * 0.5)), cv::LINE_AA, 4);
    }
  }
  return out;
}

}  // namespace sketchanim
