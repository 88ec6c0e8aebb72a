// sketchanim weights --vertices V.txt --faces F.txt --joints C.txt --bones BE.txt --out W.txt
// Bounded biharmonic weights for any 2D mesh and skeleton. Plain-text formats as in
// ../shared/data/bbw/README.md: whitespace separated, one row per line, zero-based indices.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "cli/command.h"
#include "sketchanim/rig/bbw.h"
#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"

namespace sketchanim::app {
namespace {

struct WeightsArgs {
  std::string vertices, faces, joints, bones, out;
  int threads = 2;
  int maxIterations = 100;
};

/// Rows of exactly `cols` numbers, one row per non-blank line ('#' starts a comment).
std::vector<std::vector<double>> readTable(const std::string& path, int cols, bool integers) {
  std::string text = readTextFile(path);
  std::vector<std::vector<double>> rows;
  size_t start = 0;
  int lineNo = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    start = end + 1;
    ++lineNo;
    if (auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::vector<double> row;
    const char* p = line.c_str();
    while (true) {
      while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\f' || *p == '\v') ++p;
      if (*p == '\0') break;
      const char* tokenStart = p;
      while (*p && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\f' && *p != '\v') ++p;
      std::string token(tokenStart, p);
      char* endp = nullptr;
      double v = std::strtod(token.c_str(), &endp);
      if (endp != token.c_str() + token.size() || !std::isfinite(v))
        throw inputError(path, "line " + std::to_string(lineNo) + ": '" + token + "' is not a finite number");
      if (integers && (v != std::floor(v) || std::abs(v) > 2e9))
        throw inputError(path, "line " + std::to_string(lineNo) + ": '" + token + "' is not an index");
      row.push_back(v);
    }
    if (row.empty()) continue;
    if (static_cast<int>(row.size()) != cols)
      throw inputError(path, "line " + std::to_string(lineNo) + ": expected " + std::to_string(cols) +
                                 " values, found " + std::to_string(row.size()));
    rows.push_back(std::move(row));
  }
  if (rows.empty()) throw inputError(path, "no rows");
  return rows;
}

/// Line number (1-based) of the n-th data row, for messages about a row's content.
int lineOfRow(const std::string& path, size_t row) {
  std::string text = readTextFile(path);
  size_t start = 0, seen = 0;
  int lineNo = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    start = end + 1;
    ++lineNo;
    if (auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r\f\v") == std::string::npos) continue;
    if (seen++ == row) return lineNo;
  }
  return lineNo;
}

template <typename M>
M toMatrix(const std::vector<std::vector<double>>& rows) {
  M m(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows[0].size()));
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t j = 0; j < rows[i].size(); ++j)
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          static_cast<typename M::Scalar>(rows[i][j]);
  return m;
}

void checkIndices(const std::string& path, const std::vector<std::vector<double>>& rows, double count,
                  const std::string& what) {
  for (size_t i = 0; i < rows.size(); ++i)
    for (double v : rows[i])
      if (v < 0 || v >= count)
        throw inputError(path, "line " + std::to_string(lineOfRow(path, i)) + ": index " +
                                   std::to_string(static_cast<long long>(v)) + " is out of range (" +
                                   std::to_string(static_cast<long long>(count)) + " " + what + ")");
}

int runWeights(const WeightsArgs& a, Context& ctx) {
  ctx.guardOutputs({a.vertices, a.faces, a.joints, a.bones}, {a.out});
  auto t0 = std::chrono::steady_clock::now();
  auto vRows = readTable(a.vertices, 2, false);
  auto fRows = readTable(a.faces, 3, true);
  auto cRows = readTable(a.joints, 2, false);
  auto bRows = readTable(a.bones, 2, true);
  checkIndices(a.faces, fRows, static_cast<double>(vRows.size()), "vertices");
  checkIndices(a.bones, bRows, static_cast<double>(cRows.size()), "joints");
  Eigen::MatrixX2d V = toMatrix<Eigen::MatrixX2d>(vRows);
  Eigen::MatrixX3i F = toMatrix<Eigen::MatrixX3i>(fRows);
  Eigen::MatrixX2d C = toMatrix<Eigen::MatrixX2d>(cRows);
  Eigen::MatrixX2i BE = toMatrix<Eigen::MatrixX2i>(bRows);
  for (Eigen::Index b = 0; b < BE.rows(); ++b)
    if (BE(b, 0) == BE(b, 1))
      throw inputError(a.bones, "line " + std::to_string(lineOfRow(a.bones, b)) + ": bone joins joint " +
                                    std::to_string(BE(b, 0)) + " to itself");
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Vector2d p = V.row(F(f, 0)), q = V.row(F(f, 1)), r = V.row(F(f, 2));
    double cr = (q - p).x() * (r - p).y() - (q - p).y() * (r - p).x();
    if (!(cr > 0))
      throw inputError(a.faces, "line " + std::to_string(lineOfRow(a.faces, f)) +
                                    ": triangle has non-positive signed area (must be counter-clockwise)");
  }

  BbwOptions opt;
  opt.threads = a.threads;
  opt.maxIterations = a.maxIterations;
  std::string problem;
  BbwHandles h = boneHandles(V, C, BE, opt.handleDistance2, &problem);
  if (!problem.empty()) throw inputError(a.bones, problem);
  BbwSolver solver;
  if (solver.precompute(V, F, h.vertices) == BbwStatus::Error) throw inputError(a.faces, solver.message());
  auto t1 = std::chrono::steady_clock::now();
  BbwResult res = solver.solve(h.values, opt);
  auto t2 = std::chrono::steady_clock::now();
  if (res.status == BbwStatus::Error) throw inputError(a.faces, res.message);
  if (res.status == BbwStatus::MaxIterations) ctx.warn(res.message);
  if (res.zeroRows > 0)
    ctx.warn(std::to_string(res.zeroRows) + " vertices had all-zero weights; given to the nearest bone");

  std::string text;
  text.reserve(static_cast<size_t>(res.W.size()) * 24);
  char buf[40];
  for (Eigen::Index i = 0; i < res.W.rows(); ++i) {
    for (Eigen::Index b = 0; b < res.W.cols(); ++b) {
      std::snprintf(buf, sizeof buf, b ? " %.17g" : "%.17g", res.W(i, b));
      text += buf;
    }
    text += '\n';
  }
  writeTextFileAtomic(a.out, text);
  int maxIt = 0;
  for (int it : res.iterations) maxIt = std::max(maxIt, it);
  auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
  ctx.info("weights: " + std::to_string(V.rows()) + " vertices, " + std::to_string(F.rows()) + " faces, " +
           std::to_string(BE.rows()) + " bones, " + std::to_string(h.vertices.size()) +
           " handle vertices; read+precompute " + std::to_string(ms(t1 - t0)) + " ms, solve " +
           std::to_string(ms(t2 - t1)) + " ms, max iterations " + std::to_string(maxIt));
  return 0;
}

Registrar reg("weights", "Bounded biharmonic weights for a 2D mesh and a skeleton", 70,
              [](CLI::App& sub, Context& ctx) -> Action {
                auto a = std::make_shared<WeightsArgs>();
                sub.add_option("--vertices", a->vertices, "V.txt: one vertex per line, 'x y'")->required();
                sub.add_option("--faces", a->faces, "F.txt: one triangle per line, 'i j k' (counter-clockwise)")
                    ->required();
                sub.add_option("--joints", a->joints, "C.txt: one joint per line, 'x y'")->required();
                sub.add_option("--bones", a->bones, "BE.txt: one bone per line, 'a b' (joint indices)")
                    ->required();
                sub.add_option("--out", a->out, "W.txt: one row per vertex, one column per bone")->required();
                sub.add_option("--threads", a->threads, "Threads for the per-bone solves")
                    ->capture_default_str()
                    ->check(CLI::Range(1, 64));
                sub.add_option("--max-iterations", a->maxIterations, "Active-set iterations per bone")
                    ->capture_default_str()
                    ->check(CLI::Range(1, 100000));
                return [a, &ctx] { return runWeights(*a, ctx); };
              });

}  // namespace
}  // namespace sketchanim::app
