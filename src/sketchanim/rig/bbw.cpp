// Stage 12: Bounded Biharmonic Weights with our own active-set QP on Eigen.
#include "sketchanim/rig/bbw.h"

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <queue>
#include <thread>

namespace sketchanim {
namespace {

using SpMat = Eigen::SparseMatrix<double>;  // column-major, int indices
using Ldlt = Eigen::SimplicialLDLT<SpMat, Eigen::Lower, Eigen::NaturalOrdering<int>>;

enum : char { kFree = 0, kLower = 1, kUpper = 2 };

}  // namespace

BbwHandles boneHandles(const Eigen::MatrixX2d& V, const Eigen::MatrixX2d& C,
                       const Eigen::MatrixX2i& BE, double handleDistance2, std::string* problem) {
  if (problem) problem->clear();
  const Eigen::Index nv = V.rows(), nb = BE.rows();
  Eigen::MatrixXi on = Eigen::MatrixXi::Zero(nv, nb);
  for (Eigen::Index b = 0; b < nb; ++b) {
    Eigen::Vector2d a = C.row(BE(b, 0)), c = C.row(BE(b, 1));
    Eigen::Vector2d d = c - a;
    double len2 = d.squaredNorm();
    int count = 0;
    for (Eigen::Index i = 0; i < nv; ++i) {
      Eigen::Vector2d p = V.row(i);
      double t = len2 > 0 ? (p - a).dot(d) / len2 : 0.0;
      if (t < 0 || t > 1) continue;
      if ((a + t * d - p).squaredNorm() <= handleDistance2) on(i, b) = 1, ++count;
    }
    if (count == 0 && problem && problem->empty())
      *problem = "bone " + std::to_string(b) + " (" + std::to_string(BE(b, 0)) + "-" +
                 std::to_string(BE(b, 1)) + ") has no mesh vertex on it";
  }
  std::vector<int> verts;
  for (Eigen::Index i = 0; i < nv; ++i)
    if (on.row(i).sum() > 0) verts.push_back(static_cast<int>(i));
  BbwHandles h;
  h.vertices = Eigen::Map<Eigen::VectorXi>(verts.data(), static_cast<Eigen::Index>(verts.size()));
  h.values = Eigen::MatrixXd::Zero(h.vertices.size(), nb);
  for (Eigen::Index k = 0; k < h.vertices.size(); ++k) {
    int k_on = on.row(h.vertices(k)).sum();
    for (Eigen::Index b = 0; b < nb; ++b)
      if (on(h.vertices(k), b)) h.values(k, b) = 1.0 / k_on;
  }
  return h;
}

SpMat cotangentLaplacian(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<size_t>(F.rows()) * 12);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      int i = F(f, c), j = F(f, (c + 1) % 3), k = F(f, (c + 2) % 3);
      Eigen::Vector2d u = V.row(j) - V.row(i), w = V.row(k) - V.row(i);
      double cr = std::abs(u.x() * w.y() - u.y() * w.x());
      double half = 0.5 * u.dot(w) / cr;  // cot of the angle at i, halved: edge j-k
      t.emplace_back(j, k, half);
      t.emplace_back(k, j, half);
      t.emplace_back(j, j, -half);
      t.emplace_back(k, k, -half);
    }
  }
  SpMat L(V.rows(), V.rows());
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

Eigen::VectorXd voronoiMass(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F) {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(V.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    double l[3], cosv[3], part[3];
    for (int c = 0; c < 3; ++c)  // l[c]: length of the edge opposite corner c
      l[c] = (V.row(F(f, (c + 1) % 3)) - V.row(F(f, (c + 2) % 3))).norm();
    double s = 0.5 * (l[0] + l[1] + l[2]);
    double area = std::sqrt(std::max(0.0, s * (s - l[0]) * (s - l[1]) * (s - l[2])));
    double sum = 0;
    for (int c = 0; c < 3; ++c) {
      double a = l[c], b = l[(c + 1) % 3], d = l[(c + 2) % 3];
      cosv[c] = (b * b + d * d - a * a) / (2 * b * d);
      part[c] = cosv[c] * a;  // circumcentre barycentric, unnormalised
      sum += part[c];
    }
    double q[3];
    for (int c = 0; c < 3; ++c) part[c] = part[c] / sum * area;
    for (int c = 0; c < 3; ++c) q[c] = 0.5 * (part[(c + 1) % 3] + part[(c + 2) % 3]);
    for (int c = 0; c < 3; ++c)
      if (cosv[c] < 0) {
        q[c] = 0.5 * area;
        q[(c + 1) % 3] = 0.25 * area;
        q[(c + 2) % 3] = 0.25 * area;
      }
    for (int c = 0; c < 3; ++c) m(F(f, c)) += q[c];
  }
  return m;
}

struct BbwSolver::Impl {
  std::string message;
  bool ready = false;
  Eigen::MatrixX2d V;
  Eigen::VectorXi handles;     // #H
  std::vector<int> freeVertex;  // u: mesh vertex of each free unknown, in solve order
  SpMat Quu;                   // u by u, full symmetric, in solve (fill-reducing) order
  SpMat Qub;                   // u by #H
  Ldlt full;                   // factorisation of Quu (unconstrained start)
  double diagMax = 0;

  void solveBone(const Eigen::VectorXd& rhs0, Eigen::VectorXd& x, const BbwOptions& opt,
                 int& iterations, BbwStatus& status) const;
};

BbwSolver::BbwSolver() : impl_(std::make_unique<Impl>()) {}
BbwSolver::~BbwSolver() = default;
BbwSolver::BbwSolver(BbwSolver&&) noexcept = default;
BbwSolver& BbwSolver::operator=(BbwSolver&&) noexcept = default;
const std::string& BbwSolver::message() const { return impl_->message; }

BbwStatus BbwSolver::precompute(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                                const Eigen::VectorXi& handleVertices) {
  impl_ = std::make_unique<Impl>();
  Impl& d = *impl_;
  auto fail = [&](std::string msg) {
    d.message = std::move(msg);
    d.ready = false;
    return BbwStatus::Error;
  };
  const int nv = static_cast<int>(V.rows());
  if (nv < 3 || F.rows() < 1) return fail("mesh needs at least 3 vertices and 1 triangle");
  if (!V.allFinite()) return fail("vertex coordinates are not finite");
  std::vector<char> used(nv, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      if (F(f, c) < 0 || F(f, c) >= nv)
        return fail("triangle " + std::to_string(f) + " has a vertex index out of range");
      used[F(f, c)] = 1;
    }
    Eigen::Vector2d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    double cr = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (!(cr > 0)) return fail("triangle " + std::to_string(f) + " has non-positive area");
  }
  for (int i = 0; i < nv; ++i)
    if (!used[i]) return fail("vertex " + std::to_string(i) + " is in no triangle");
  std::vector<char> isHandle(nv, 0);
  for (Eigen::Index k = 0; k < handleVertices.size(); ++k) {
    int h = handleVertices(k);
    if (h < 0 || h >= nv) return fail("handle vertex index out of range");
    if (k > 0 && h <= handleVertices(k - 1)) return fail("handle vertices must be increasing");
    isHandle[h] = 1;
  }
  if (handleVertices.size() == 0) return fail("no handle vertices");

  // Every connected part of the mesh must hold a handle, or Q_uu is singular.
  {
    std::vector<std::vector<int>> adj(nv);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int c = 0; c < 3; ++c) adj[F(f, c)].push_back(F(f, (c + 1) % 3)), adj[F(f, (c + 1) % 3)].push_back(F(f, c));
    std::vector<char> seen(nv, 0);
    std::queue<int> q;
    for (Eigen::Index k = 0; k < handleVertices.size(); ++k) seen[handleVertices(k)] = 1, q.push(handleVertices(k));
    while (!q.empty()) {
      int v = q.front();
      q.pop();
      for (int w : adj[v])
        if (!seen[w]) seen[w] = 1, q.push(w);
    }
    for (int i = 0; i < nv; ++i)
      if (!seen[i]) return fail("vertex " + std::to_string(i) + " is in a part of the mesh without bones");
  }

  SpMat L = cotangentLaplacian(V, F);
  Eigen::VectorXd m = voronoiMass(V, F);
  if (!(m.minCoeff() > 0)) return fail("degenerate mesh (zero vertex area)");
  Eigen::VectorXd minv = m.cwiseInverse();
  SpMat Q = (L * minv.asDiagonal() * L).pruned();

  // Split into free (u) and handle parts; order the free part with AMD once.
  std::vector<int> freeIdx(nv, -1), handleIdx(nv, -1);
  std::vector<int> freeList;
  for (int i = 0; i < nv; ++i)
    if (!isHandle[i]) freeIdx[i] = static_cast<int>(freeList.size()), freeList.push_back(i);
  for (Eigen::Index k = 0; k < handleVertices.size(); ++k) handleIdx[handleVertices(k)] = static_cast<int>(k);
  const int u = static_cast<int>(freeList.size());
  d.V = V;
  d.handles = handleVertices;
  if (u == 0) {
    d.ready = true;
    return BbwStatus::Converged;
  }
  std::vector<Eigen::Triplet<double>> tuu, tub;
  for (int j = 0; j < nv; ++j)
    for (SpMat::InnerIterator it(Q, j); it; ++it) {
      int i = static_cast<int>(it.row());
      if (freeIdx[i] < 0) continue;
      if (freeIdx[j] >= 0) tuu.emplace_back(freeIdx[i], freeIdx[j], it.value());
      else tub.emplace_back(freeIdx[i], handleIdx[j], it.value());
    }
  SpMat Quu0(u, u);
  Quu0.setFromTriplets(tuu.begin(), tuu.end());
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> pinv;
  Eigen::AMDOrdering<int> amd;
  amd(Quu0, pinv);
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> p = pinv.inverse();
  const Eigen::VectorXi& newOf = p.indices();  // old free index -> solve position
  d.freeVertex.assign(u, -1);
  for (int k = 0; k < u; ++k) d.freeVertex[newOf(k)] = freeList[k];
  for (auto& t : tuu) t = Eigen::Triplet<double>(newOf(t.row()), newOf(t.col()), t.value());
  for (auto& t : tub) t = Eigen::Triplet<double>(newOf(t.row()), t.col(), t.value());
  d.Quu.resize(u, u);
  d.Quu.setFromTriplets(tuu.begin(), tuu.end());
  d.Qub.resize(u, handleVertices.size());
  d.Qub.setFromTriplets(tub.begin(), tub.end());
  d.diagMax = d.Quu.diagonal().cwiseAbs().maxCoeff();
  d.full.compute(d.Quu);
  if (d.full.info() != Eigen::Success) return fail("biharmonic system could not be factorised");
  d.ready = true;
  return BbwStatus::Converged;
}

void BbwSolver::Impl::solveBone(const Eigen::VectorXd& rhs0, Eigen::VectorXd& x,
                                const BbwOptions& opt, int& iterations, BbwStatus& status) const {
  const int u = static_cast<int>(Quu.rows());
  const double tolW = opt.tolerance, tolG = opt.tolerance * diagMax;
  std::vector<char> state(u, kFree);
  std::vector<int> pos(u, -1);
  std::vector<int> freeList;
  Eigen::VectorXd rhs, sol;
  Ldlt ldlt;
  const int* outer = Quu.outerIndexPtr();
  const int* inner = Quu.innerIndexPtr();
  const double* val = Quu.valuePtr();
  iterations = 0;
  status = BbwStatus::MaxIterations;
  for (int it = 0;; ++it) {
    int changed = 0;
    // Release active bounds whose multipliers have the wrong sign (gradient
    // g = Qx + rhs0 must push against the bound: g >= 0 at 0, g <= 0 at 1).
    if (it > 0) {
      // After many iterations release only the worst one (guards against cycling).
      const bool one = it >= 60;
      int worst = -1;
      double worstG = 0;
      for (int i = 0; i < u; ++i) {
        if (state[i] == kFree) continue;
        double g = rhs0(i);
        for (int k = outer[i]; k < outer[i + 1]; ++k) g += val[k] * x(inner[k]);
        double wrong = state[i] == kLower ? -g : g;
        if (wrong > tolG) {
          if (one) {
            if (wrong > worstG) worstG = wrong, worst = i;
          } else {
            state[i] = kFree, ++changed;
          }
        }
      }
      if (one && worst >= 0) state[worst] = kFree, ++changed;
    }
    for (int i = 0; i < u; ++i) {
      if (state[i] != kFree) continue;
      if (x(i) < -tolW) state[i] = kLower, ++changed;
      else if (x(i) > 1 + tolW) state[i] = kUpper, ++changed;
    }
    std::fill(pos.begin(), pos.end(), -1);
    if (changed == 0) {
      status = BbwStatus::Converged;
      break;
    }
    if (iterations >= opt.maxIterations) break;
    ++iterations;

    // Reduced system on the free unknowns (their order is kept, so the
    // fill-reducing order of precompute() carries over).
    freeList.clear();
    for (int i = 0; i < u; ++i) {
      if (state[i] == kFree) pos[i] = static_cast<int>(freeList.size()), freeList.push_back(i);
      else x(i) = state[i] == kUpper ? 1.0 : 0.0;
    }
    const int nf = static_cast<int>(freeList.size());
    if (nf == 0) continue;
    rhs.resize(nf);
    for (int k = 0; k < nf; ++k) rhs(k) = -rhs0(freeList[k]);
    for (int j = 0; j < u; ++j) {
      if (state[j] != kUpper) continue;
      for (int k = outer[j]; k < outer[j + 1]; ++k)
        if (pos[inner[k]] >= 0) rhs(pos[inner[k]]) -= val[k];
    }
    SpMat A(nf, nf);
    {
      std::vector<int> aOuter(nf + 1, 0), aInner;
      std::vector<double> aVal;
      aInner.reserve(Quu.nonZeros() / 2 + u);
      aVal.reserve(Quu.nonZeros() / 2 + u);
      for (int c = 0; c < nf; ++c) {
        int j = freeList[c];
        for (int k = outer[j]; k < outer[j + 1]; ++k) {
          int i = inner[k];
          if (i >= j && pos[i] >= 0) aInner.push_back(pos[i]), aVal.push_back(val[k]);
        }
        aOuter[c + 1] = static_cast<int>(aInner.size());
      }
      A = Eigen::Map<const SpMat>(nf, nf, static_cast<int>(aInner.size()), aOuter.data(),
                                  aInner.data(), aVal.data());
    }
    ldlt.compute(A);
    if (ldlt.info() != Eigen::Success) {
      status = BbwStatus::Error;
      break;
    }
    sol = ldlt.solve(rhs);
    for (int k = 0; k < nf; ++k) x(freeList[k]) = sol(k);
  }
}

BbwResult BbwSolver::solve(const Eigen::MatrixXd& values, const BbwOptions& opt) const {
  const Impl& d = *impl_;
  BbwResult res;
  if (!d.ready) {
    res.message = d.message.empty() ? "precompute() has not succeeded" : d.message;
    return res;
  }
  const Eigen::Index nb = values.cols(), nh = d.handles.size(), nv = d.V.rows();
  if (values.rows() != nh || nb < 1) {
    res.message = "handle values must be #handles by #bones (at least one bone)";
    return res;
  }
  if (!values.allFinite()) {
    res.message = "handle values are not finite";
    return res;
  }
  const int u = static_cast<int>(d.Quu.rows());
  Eigen::MatrixXd rhs0 = Eigen::MatrixXd::Zero(u, nb), X = Eigen::MatrixXd::Zero(u, nb);
  res.iterations.assign(nb, 0);
  res.boneStatus.assign(nb, BbwStatus::Converged);
  if (u > 0) {
    rhs0 = d.Qub * values;
    X = -d.full.solve(rhs0);
    std::atomic<int> next{0};
    auto work = [&]() {
      Eigen::VectorXd x, r;
      for (int b = next++; b < nb; b = next++) {
        x = X.col(b);
        r = rhs0.col(b);
        d.solveBone(r, x, opt, res.iterations[b], res.boneStatus[b]);
        X.col(b) = x;
      }
    };
    int threads = std::clamp(opt.threads, 1, static_cast<int>(nb));
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
  }

  Eigen::MatrixXd W(nv, nb);
  for (Eigen::Index k = 0; k < nh; ++k) W.row(d.handles(k)) = values.row(k);
  for (int i = 0; i < u; ++i) W.row(d.freeVertex[i]) = X.row(i);
  W = W.cwiseMax(0.0).cwiseMin(1.0);
  for (Eigen::Index i = 0; i < nv; ++i) {
    double s = W.row(i).sum();
    if (s > 0) {
      W.row(i) /= s;
      continue;
    }
    ++res.zeroRows;
    Eigen::Index best = 0;
    double bestD = std::numeric_limits<double>::infinity();
    for (Eigen::Index k = 0; k < nh; ++k) {
      double dd = (d.V.row(d.handles(k)) - d.V.row(i)).squaredNorm();
      if (dd < bestD) bestD = dd, best = k;
    }
    W.row(i) = values.row(best) / values.row(best).sum();
  }
  res.W = std::move(W);
  res.status = BbwStatus::Converged;
  for (Eigen::Index b = 0; b < nb; ++b) {
    if (res.boneStatus[b] == BbwStatus::Error) {
      res.status = BbwStatus::Error;
      res.message = "bone " + std::to_string(b) + ": reduced system could not be factorised";
    } else if (res.boneStatus[b] == BbwStatus::MaxIterations && res.status != BbwStatus::Error) {
      res.status = BbwStatus::MaxIterations;
      res.message = "bone " + std::to_string(b) + " did not converge in " +
                    std::to_string(opt.maxIterations) + " iterations";
    }
  }
  return res;
}

BbwResult boundedBiharmonicWeights(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                                   const Eigen::MatrixX2d& C, const Eigen::MatrixX2i& BE,
                                   const BbwOptions& options) {
  BbwResult res;
  if (BE.rows() < 1) {
    res.message = "no bones";
    return res;
  }
  for (Eigen::Index b = 0; b < BE.rows(); ++b)
    for (int e = 0; e < 2; ++e)
      if (BE(b, e) < 0 || BE(b, e) >= C.rows()) {
        res.message = "bone " + std::to_string(b) + " has a joint index out of range";
        return res;
      }
  std::string problem;
  BbwHandles h = boneHandles(V, C, BE, options.handleDistance2, &problem);
  if (!problem.empty()) {
    res.message = problem;
    return res;
  }
  BbwSolver solver;
  if (solver.precompute(V, F, h.vertices) == BbwStatus::Error) {
    res.message = solver.message();
    return res;
  }
  return solver.solve(h.values, options);
}

}  // namespace sketchanim
