// Speed of bounded biharmonic weights (stage 12). The libigl reference cases
// stick_s/m/l are read from /work/shared/data/bbw when present (skipped
// otherwise; see its README for libigl's timings on the same problems); a
// generated case (buildMesh on a five-lobed star) always runs. Wall time
// (UseRealTime) and process CPU time are both reported.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "bench_shapes.h"
#include "sketchanim/rig/bbw.h"
#include "sketchanim/rig/mesh.h"

namespace {

const char* kRefDir = "/work/shared/data/bbw";

Eigen::MatrixXd readMatrix(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::vector<double> row;
    double v;
    while (ss >> v) row.push_back(v);
    if (!row.empty()) rows.push_back(row);
  }
  Eigen::MatrixXd m(rows.size(), rows.empty() ? 0 : rows[0].size());
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t j = 0; j < rows[i].size(); ++j) m(i, j) = rows[i][j];
  return m;
}

struct RefCase {
  bool ok = false;
  Eigen::MatrixX2d V, C;
  Eigen::MatrixX3i F;
  Eigen::MatrixX2i BE;
  Eigen::MatrixXd W;
};

const RefCase& refCase(const std::string& name) {
  static std::map<std::string, RefCase> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  RefCase& c = cache[name];
  std::string p = std::string(kRefDir) + "/" + name;
  if (!std::filesystem::exists(p + ".V.txt")) return c;
  c.V = readMatrix(p + ".V.txt");
  c.F = readMatrix(p + ".F.txt").cast<int>();
  c.C = readMatrix(p + ".C.txt");
  c.BE = readMatrix(p + ".BE.txt").cast<int>();
  c.W = readMatrix(p + ".W.txt");
  c.ok = c.V.rows() > 0;
  return c;
}

void report(benchmark::State& state, const sketchanim::BbwResult& r, const Eigen::MatrixXd* ref) {
  int maxIt = 0;
  for (int i : r.iterations) maxIt = std::max(maxIt, i);
  state.counters["maxIterations"] = maxIt;
  state.counters["vertices"] = static_cast<double>(r.W.rows());
  if (ref && ref->rows() == r.W.rows() && ref->cols() == r.W.cols())
    state.counters["maxAbsDiffVsLibigl"] = (r.W - *ref).cwiseAbs().maxCoeff();
  if (r.status != sketchanim::BbwStatus::Converged) state.SkipWithError(r.message.c_str());
}

// Whole computation as igl::bbw does it (handles, Q, factorisations, active set).
void BM_BbwStick(benchmark::State& state, const char* name) {
  const RefCase& c = refCase(name);
  if (!c.ok) {
    state.SkipWithError("reference data not present");
    return;
  }
  sketchanim::BbwOptions opt;
  opt.threads = static_cast<int>(state.range(0));
  sketchanim::BbwResult r;
  for (auto _ : state) {
    r = sketchanim::boundedBiharmonicWeights(c.V, c.F, c.C, c.BE, opt);
    benchmark::DoNotOptimize(r.W.data());
  }
  report(state, r, &c.W);
}
BENCHMARK_CAPTURE(BM_BbwStick, stick_s, "stick_s")->ArgName("threads")->Arg(1)->Arg(2)
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BbwStick, stick_m, "stick_m")->ArgName("threads")->Arg(1)->Arg(2)
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BbwStick, stick_l, "stick_l")->ArgName("threads")->Arg(1)->Arg(2)
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond)->Iterations(3);

// The pipeline's case: a mesh from buildMesh (five-lobed star, ~4 px spacing).
void BM_BbwGeneratedStar(benchmark::State& state) {
  auto radius = [](double t) { return 150.0 * (1.0 + 0.35 * std::cos(5 * t)); };
  const int n = 300;
  Eigen::MatrixX2d boundary(n, 2);
  for (int i = 0; i < n; ++i) {
    double t = 2 * M_PI * i / n;
    boundary.row(i) << 256 + radius(t) * std::cos(t), 256 + radius(t) * std::sin(t);
  }
  sketchanim::Skeleton s;
  s.joints.resize(11, 2);
  s.bones.resize(10, 2);
  s.joints.row(0) << 256, 256;
  for (int k = 0; k < 5; ++k) {
    double t = 2 * M_PI * k / 5;
    s.joints.row(1 + k) << 256 + 90 * std::cos(t), 256 + 90 * std::sin(t);
    s.joints.row(6 + k) << 256 + 180 * std::cos(t), 256 + 180 * std::sin(t);
    s.bones.row(k) << 0, 1 + k;
    s.bones.row(5 + k) << 1 + k, 6 + k;
  }
  sketchanim::MeshResult m = sketchanim::buildMesh(boundary, s);
  if (m.status == sketchanim::MeshResult::Status::Error) {
    state.SkipWithError(m.message.c_str());
    return;
  }
  sketchanim::BbwOptions opt;
  opt.threads = static_cast<int>(state.range(0));
  sketchanim::BbwResult r;
  for (auto _ : state) {
    r = sketchanim::boundedBiharmonicWeights(m.mesh.V, m.mesh.F, s.joints, s.bones, opt);
    benchmark::DoNotOptimize(r.W.data());
  }
  report(state, r, nullptr);
}
BENCHMARK(BM_BbwGeneratedStar)->ArgName("threads")->Arg(1)->Arg(2)
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

// Issue 6 sizes: ~500, ~2,000 and ~8,000 vertices with 14 bones, a
// seven-limbed figure (centre -> 7 x (mid, tip)) meshed by buildMesh with the
// interior spacing adjusted to the vertex count (the counter reports it).
struct SizedCase {
  bool ok = false;
  std::string error;
  sketchanim::Mesh mesh;
  sketchanim::Skeleton skeleton;
};

const SizedCase& sizedCase(int targetVertices) {
  static std::map<int, SizedCase> cache;
  auto it = cache.find(targetVertices);
  if (it != cache.end()) return it->second;
  SizedCase& c = cache[targetVertices];
  const sketchanim::Skeleton star = sketchanim::bench::lobedSkeleton();
  c.skeleton.joints = star.joints;
  c.skeleton.bones = star.bones;
  sketchanim::MeshOptions mo;
  mo.spacing = std::sqrt(190000.0 / targetVertices);  // area ~ 1.9e5 px^2, then refined
  for (int round = 0; round < 4; ++round) {
    const int n = static_cast<int>(3400 / mo.spacing);  // boundary points ~ spacing apart (perimeter ~3400 px)
    const Eigen::MatrixX2d boundary = sketchanim::bench::lobedBoundary(n);
    sketchanim::MeshResult m = sketchanim::buildMesh(boundary, c.skeleton, mo);
    if (m.status == sketchanim::MeshResult::Status::Error) {
      c.error = "buildMesh: " + m.message;
      return c;
    }
    c.mesh = m.mesh;
    const double ratio = static_cast<double>(c.mesh.V.rows()) / targetVertices;
    if (std::abs(ratio - 1) < 0.08) break;
    mo.spacing *= std::sqrt(ratio);
  }
  c.ok = true;
  return c;
}

void BM_BbwSized(benchmark::State& state) {
  const SizedCase& c = sizedCase(static_cast<int>(state.range(0)));
  if (!c.ok) {
    state.SkipWithError(c.error.c_str());
    return;
  }
  sketchanim::BbwOptions opt;
  opt.threads = static_cast<int>(state.range(1));
  sketchanim::BbwResult r;
  for (auto _ : state) {
    r = sketchanim::boundedBiharmonicWeights(c.mesh.V, c.mesh.F, c.skeleton.joints, c.skeleton.bones, opt);
    benchmark::DoNotOptimize(r.W.data());
  }
  state.counters["bones"] = static_cast<double>(c.skeleton.boneCount());
  report(state, r, nullptr);
}
BENCHMARK(BM_BbwSized)->ArgNames({"vertices", "threads"})->ArgsProduct({{500, 2000, 8000}, {1, 2}})
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

}  // namespace
