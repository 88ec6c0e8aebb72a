#include "sketchanim/core/skeleton.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <queue>
#include <set>
#include <sstream>

#include "sketchanim/core/error.h"
#include "sketchanim/core/json_input.h"

namespace sketchanim {
using nlohmann::json;


namespace {

std::string boneLabel(const Skeleton& s, int b) {
  std::ostringstream ss;
  ss << "bone " << b << " (" << s.bones(b, 0) << "-" << s.bones(b, 1) << ")";
  return ss.str();
}

std::string jointLabel(const Skeleton& s, int j) {
  std::string label = "joint " + std::to_string(j);
  if (j >= 0 && j < static_cast<int>(s.names.size()) && !s.names[j].empty())
    label += " (" + s.names[j] + ")";
  return label;
}

// Union-find used to find cycles and connectivity.
struct DisjointSets {
  std::vector<int> parent;
  explicit DisjointSets(int n) : parent(n) {
    for (int i = 0; i < n; ++i) parent[i] = i;
  }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  bool unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    parent[std::max(a, b)] = std::min(a, b);
    return true;
  }
};

std::string fmt(double v) {
  std::ostringstream ss;
  ss.precision(6);
  ss << v;
  return ss.str();
}

}  // namespace

/// Coordinates beyond this many pixels from the origin are refused: no image
/// is that large, and squaring them would overflow the geometry.
constexpr double kMaxCoordinate = 1e6;

std::string skeletonProblem(const Skeleton& s) {
  const int nj = s.jointCount(), nb = s.boneCount();
  if (static_cast<int>(s.names.size()) != nj)
    return "has " + std::to_string(s.names.size()) + " names for " + std::to_string(nj) + " joints";
  if (nj < 2) return "needs at least 2 joints, has " + std::to_string(nj);
  for (int j = 0; j < nj; ++j) {
    if (!std::isfinite(s.joints(j, 0)) || !std::isfinite(s.joints(j, 1)))
      return jointLabel(s, j) + " has a coordinate that is not a finite number";
    if (std::abs(s.joints(j, 0)) > kMaxCoordinate || std::abs(s.joints(j, 1)) > kMaxCoordinate)
      return jointLabel(s, j) + " at (" + fmt(s.joints(j, 0)) + ", " + fmt(s.joints(j, 1)) +
             ") is beyond the coordinate limit of " + fmt(kMaxCoordinate) + " pixels";
  }
  {
    std::set<std::string> seen;
    for (int j = 0; j < nj; ++j) {
      if (!seen.insert(s.names[j]).second)
        return jointLabel(s, j) + " has the same name as an earlier joint";
    }
  }
  if (nb < 1) return "has no bones; bones must join the joints into one tree";
  std::set<std::pair<int, int>> seenBones;
  for (int b = 0; b < nb; ++b) {
    int a = s.bones(b, 0), c = s.bones(b, 1);
    if (a < 0 || a >= nj || c < 0 || c >= nj)
      return boneLabel(s, b) + " refers to a joint that does not exist (joints are 0.." +
             std::to_string(nj - 1) + ")";
    if (a == c) return boneLabel(s, b) + " joins a joint to itself";
    if (!seenBones.insert({std::min(a, c), std::max(a, c)}).second)
      return boneLabel(s, b) + " duplicates an earlier bone";
  }
  DisjointSets sets(nj);
  for (int b = 0; b < nb; ++b) {
    if (!sets.unite(s.bones(b, 0), s.bones(b, 1)))
      return boneLabel(s, b) + " closes a cycle; the bones must form a tree";
  }
  for (int j = 1; j < nj; ++j) {
    if (sets.find(j) != sets.find(0))
      return jointLabel(s, j) + " is not connected to joint 0; the bones must form one tree";
  }
  if (!s.depth.empty() && static_cast<int>(s.depth.size()) != nj)
    return "has depth values for " + std::to_string(s.depth.size()) + " of " + std::to_string(nj) +
           " joints";
  for (int j = 0; j < static_cast<int>(s.depth.size()); ++j) {
    if (s.depth[j] && !std::isfinite(*s.depth[j]))
      return jointLabel(s, j) + " has a depth that is not a finite number";
  }
  return "";
}

std::vector<std::string> skeletonWarnings(const Skeleton& s, double minLength) {
  std::vector<std::string> out;
  for (int b = 0; b < s.boneCount(); ++b) {
    const int a = s.bones(b, 0), c = s.bones(b, 1);
    const double len = (s.joints.row(a) - s.joints.row(c)).norm();
    if (len < minLength)
      out.push_back(boneLabel(s, b) + " has zero length (" + jointLabel(s, a) + " and " + jointLabel(s, c) +
                    " coincide); its direction is undefined");
  }
  return out;
}

std::string jointOutsideImage(const Skeleton& s, int width, int height) {
  for (int j = 0; j < s.jointCount(); ++j) {
    double x = s.joints(j, 0), y = s.joints(j, 1);
    if (!(x >= 0 && y >= 0 && x <= width && y <= height))
      return jointLabel(s, j) + " at (" + fmt(x) + ", " + fmt(y) + ") is outside the " +
             std::to_string(width) + "x" + std::to_string(height) + " image";
  }
  return "";
}

namespace {

double numberField(const json& obj, const char* key, const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) throw InputError(where + " has no \"" + key + "\"");
  if (!it->is_number()) throw InputError(where + " \"" + key + "\" is not a number");
  return it->get<double>();
}

int intField(const json& obj, const char* key, const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) throw InputError(where + " has no \"" + key + "\"");
  if (!it->is_number_integer() && !it->is_number_unsigned())
    throw InputError(where + " \"" + key + "\" is not a whole number");
  long long v = it->get<long long>();
  if (v <= 0 || v > 1000000) throw InputError(where + " \"" + key + "\" is out of range");
  return static_cast<int>(v);
}

constexpr int kMaxJoints = 1000;

Skeleton skeletonFromJson(const json& doc) {
  if (!doc.is_object()) throw InputError("is not a JSON object with \"joints\" and \"bones\"");
  Skeleton s;
  if (auto it = doc.find("image"); it != doc.end() && !it->is_null()) {
    if (!it->is_object()) throw InputError("\"image\" is not an object");
    s.imageWidth = intField(*it, "width", "\"image\"");
    s.imageHeight = intField(*it, "height", "\"image\"");
  }
  auto jit = doc.find("joints");
  if (jit == doc.end()) throw InputError("has no \"joints\" list");
  if (!jit->is_array()) throw InputError("\"joints\" is not a list");
  if (jit->size() > static_cast<std::size_t>(kMaxJoints))
    throw InputError("has " + std::to_string(jit->size()) + " joints; the limit is " +
                     std::to_string(kMaxJoints));
  const int nj = static_cast<int>(jit->size());
  s.joints.resize(nj, 2);
  s.names.resize(nj);
  bool anyDepth = false;
  std::vector<std::optional<double>> depth(nj);
  for (int j = 0; j < nj; ++j) {
    const json& jo = (*jit)[j];
    std::string where = "joint " + std::to_string(j);
    if (!jo.is_object()) throw InputError(where + " is not an object with \"x\" and \"y\"");
    s.joints(j, 0) = numberField(jo, "x", where);
    s.joints(j, 1) = numberField(jo, "y", where);
    if (auto n = jo.find("name"); n != jo.end() && !n->is_null()) {
      if (!n->is_string()) throw InputError(where + " \"name\" is not a string");
      s.names[j] = n->get<std::string>();
      if (s.names[j].empty()) throw InputError(where + " has an empty name");
    } else {
      s.names[j] = "j" + std::to_string(j);
    }
    if (auto d = jo.find("depth"); d != jo.end() && !d->is_null()) {
      if (!d->is_number()) throw InputError(where + " \"depth\" is not a number");
      depth[j] = d->get<double>();
      anyDepth = true;
    }
  }
  if (anyDepth) s.depth = std::move(depth);
  auto bit = doc.find("bones");
  if (bit == doc.end()) throw InputError("has no \"bones\" list");
  if (!bit->is_array()) throw InputError("\"bones\" is not a list");
  const int nb = static_cast<int>(bit->size());
  if (nb > kMaxJoints) throw InputError("has " + std::to_string(nb) + " bones; the limit is " +
                                        std::to_string(kMaxJoints - 1));
  s.bones.resize(nb, 2);
  for (int b = 0; b < nb; ++b) {
    const json& bo = (*bit)[b];
    std::string where = "bone " + std::to_string(b);
    if (!bo.is_array() || bo.size() != 2)
      throw InputError(where + " is not a pair of joint indices [a, b]");
    for (int k = 0; k < 2; ++k) {
      if (!bo[k].is_number_integer() && !bo[k].is_number_unsigned())
        throw InputError(where + " has an index that is not a whole number");
      long long v = bo[k].get<long long>();
      if (v < 0 || v >= nj)
        throw InputError(where + " refers to joint " + std::to_string(v) +
                         ", which does not exist (joints are 0.." + std::to_string(nj - 1) + ")");
      s.bones(b, k) = static_cast<int>(v);
    }
  }
  if (std::string p = skeletonProblem(s); !p.empty()) throw InputError(p);
  return s;
}

}  // namespace

Skeleton parseSkeletonJson(const std::string& text, const std::string& source) {
  return detail::parseJsonInput(text, source, skeletonFromJson);
}

std::string skeletonToJson(const Skeleton& s) {
  json doc = json::object();
  if (s.imageWidth && s.imageHeight)
    doc["image"] = {{"width", *s.imageWidth}, {"height", *s.imageHeight}};
  json joints = json::array();
  for (int j = 0; j < s.jointCount(); ++j) {
    std::string name = std::to_string(j);
    name = j < static_cast<int>(s.names.size()) ? s.names[j] : name.insert(0, "j");
    json jo = {{"name", name},
               {"x", s.joints(j, 0)},
               {"y", s.joints(j, 1)}};
    if (j < static_cast<int>(s.depth.size()) && s.depth[j]) jo["depth"] = *s.depth[j];
    joints.push_back(std::move(jo));
  }
  doc["joints"] = std::move(joints);
  json bones = json::array();
  for (int b = 0; b < s.boneCount(); ++b) bones.push_back({s.bones(b, 0), s.bones(b, 1)});
  doc["bones"] = std::move(bones);
  return doc.dump(1) + "\n";
}

std::vector<std::vector<std::pair<int, int>>> adjacency(const Skeleton& s) {
  std::vector<std::vector<std::pair<int, int>>> adj(s.jointCount());
  for (int b = 0; b < s.boneCount(); ++b) {
    adj[s.bones(b, 0)].push_back({s.bones(b, 1), b});
    adj[s.bones(b, 1)].push_back({s.bones(b, 0), b});
  }
  for (auto& list : adj) std::sort(list.begin(), list.end());
  return adj;
}

int chooseRoot(const Skeleton& s) {
  const int nj = s.jointCount();
  auto adj = adjacency(s);
  std::vector<int> leaves;
  for (int j = 0; j < nj; ++j)
    if (adj[j].size() == 1) leaves.push_back(j);
  // In a tree the shortest path is the unique path: one traversal per candidate.
  int best = -1;
  double bestSum = std::numeric_limits<double>::infinity();
  std::vector<double> dist(nj);
  std::vector<int> stack;
  for (int c = 0; c < nj; ++c) {
    if (adj[c].size() < 2) continue;
    std::fill(dist.begin(), dist.end(), -1.0);
    dist[c] = 0;
    stack.assign(1, c);
    while (!stack.empty()) {
      int u = stack.back();
      stack.pop_back();
      for (auto [v, b] : adj[u]) {
        if (dist[v] >= 0) continue;
        dist[v] = dist[u] + (s.joints.row(u) - s.joints.row(v)).norm();
        stack.push_back(v);
      }
    }
    double sum = 0;
    for (int l : leaves) sum += dist[l];
    double tol = 1e-9 * std::max(1.0, std::abs(bestSum));
    if (best < 0 || sum < bestSum - tol) {
      best = c;
      bestSum = sum;
    } else if (std::abs(sum - bestSum) <= tol && adj[c].size() > adj[best].size()) {
      best = c;  // tie: higher degree wins; lower index wins otherwise (c > best here)
      bestSum = std::min(bestSum, sum);
    }
  }
  return best < 0 ? 0 : best;
}

TreeOrder bfsOrder(const Skeleton& s, int root) {
  const int nj = s.jointCount();
  auto adj = adjacency(s);
  TreeOrder t;
  t.root = root;
  t.parent.assign(nj, -1);
  t.parentBone.assign(nj, -1);
  t.depth.assign(nj, -1);
  std::queue<int> queue;
  queue.push(root);
  t.depth[root] = 0;
  while (!queue.empty()) {
    int u = queue.front();
    queue.pop();
    t.order.push_back(u);
    for (auto [v, b] : adj[u]) {
      if (t.depth[v] >= 0) continue;
      t.depth[v] = t.depth[u] + 1;
      t.parent[v] = u;
      t.parentBone[v] = b;
      queue.push(v);
    }
  }
  return t;
}

}  // namespace sketchanim
