#include "studio/studio_state.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/core.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"
#include "sketchanim/io/gif.h"
#include "sketchanim/io/image_io.h"
#include "sketchanim/core/skeleton.h"
#include "sketchanim/io/json_files.h"
#include "studio/studio_child.h"
#include "studio/studio_sniff.h"
#include "studio/studio_zip.h"

namespace sketchanim::app::studio {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

std::string randomId() {
  unsigned char b[16] = {};
  std::ifstream f("/dev/urandom", std::ios::binary);
  if (!f.read(reinterpret_cast<char*>(b), sizeof b)) throw std::runtime_error("cannot read /dev/urandom");
  static const char* hex = "0123456789abcdef";
  std::string s;
  for (unsigned char c : b) {
    s.push_back(hex[c >> 4]);
    s.push_back(hex[c & 15]);
  }
  return s;
}

struct Studio::Project {
  std::string id;
  fs::path dir;
  Clock::time_point lastUsed;
  bool hasSketch = false;
  int sketchW = 0, sketchH = 0;
  std::string sketchType;
  std::string videoType;  // "" = no video; the file is dir/video.<type>
  VideoState videoState = VideoState::None;
  std::string videoError, videoJob, videoWarning;
  int videoW = 0, videoH = 0, videoFrames = 0, videoTotalFrames = 0;
  double videoFps = 0;
  int restFrame = 0;
  json skeleton;        // null or the video skeleton (skeletonToJson)
  json sketchSkeleton;  // null or the sketch skeleton
  std::vector<std::string> jobs;
  Gens gens;
  int activeJobs = 0;  // queued + running
  fs::path videoPath() const { return dir / ("video." + videoType); }
};

struct Studio::Job {
  std::string id, project;
  JobKind kind = JobKind::Frames;
  std::shared_ptr<Project> proj;
  fs::path dir;
  JobState state = JobState::Queued;
  std::string error;
  std::vector<std::string> warnings;
  json result = nullptr;
  json options = json::object();
  bool hasStarted = false;
  Clock::time_point started, ended;
  bool cancelRequested = false;
  std::string cancelReason;
  pid_t pid = 0;
  Gens gens;
  bool hadSketchSkeleton = false;
  std::vector<std::pair<std::string, std::string>> scrub;  // path text -> what to show instead
};

namespace {

const char* kFramePattern = "%06d.jpg";

std::string frameName(int n) {
  char buf[32];
  std::snprintf(buf, sizeof buf, kFramePattern, n);
  return buf;
}

bool fileExists(const fs::path& p) {
  std::error_code ec;
  return fs::exists(p, ec);
}

void linkOrCopy(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::create_hard_link(from, to, ec);
  if (ec) fs::copy_file(from, to, fs::copy_options::overwrite_existing);
}

void replaceAll(std::string& s, const std::string& from, const std::string& to) {
  if (from.empty()) return;
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
}

std::string oneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

/// The last `maxBytes` of a file (stderr of a job may be long).
std::string readTail(const fs::path& p, std::size_t maxBytes) {
  std::ifstream f(p, std::ios::binary | std::ios::ate);
  if (!f) return "";
  auto size = static_cast<std::size_t>(f.tellg());
  std::size_t start = size > maxBytes ? size - maxBytes : 0;
  f.seekg(static_cast<std::streamoff>(start));
  std::string s(size - start, '\0');
  f.read(s.data(), static_cast<std::streamsize>(s.size()));
  return s;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    out.push_back(l);
  }
  return out;
}

json stagesFromProgress(const fs::path& file) {
  json stages = json::array();
  std::vector<std::pair<std::string, double>> seen;
  for (const auto& l : lines(readTail(file, 1u << 20))) {
    auto tab = l.rfind('\t');
    if (tab == std::string::npos || tab == 0) continue;
    std::string name = l.substr(0, tab);
    char* end = nullptr;
    std::string num = l.substr(tab + 1);
    double f = std::strtod(num.c_str(), &end);
    if (end == num.c_str() || !std::isfinite(f)) continue;
    f = std::clamp(f, 0.0, 1.0);
    auto it = std::find_if(seen.begin(), seen.end(), [&](const auto& s) { return s.first == name; });
    if (it == seen.end())
      seen.emplace_back(name, f);
    else
      it->second = f;
  }
  for (const auto& [name, f] : seen) stages.push_back({{"name", name}, {"fraction", f}});
  return stages;
}

json skeletonJsonOf(const Skeleton& s) { return json::parse(skeletonToJson(s)); }

Skeleton parseSkeletonValue(const json& value, const std::string& source) {
  if (!value.is_object()) throw ApiError(400, source + " must be a JSON object (the skeleton format)");
  try {
    return parseSkeletonJson(value.dump(), source);
  } catch (const InputError& e) {
    throw ApiError(422, oneLine(e.what()));
  }
}

/// Decodes the uploaded sketch (first frame of a GIF) to BGRA.
cv::Mat decodeSketch(std::string bytes, const std::string& type) {
  ImageLimits limits;
  try {
    if (type == "gif") {
      gif::GifDecoder d(std::move(bytes), "sketch", limits.maxSide, 100000, false);
      if (static_cast<long long>(d.width()) * d.height() > limits.maxPixels)
        throw ApiError(422, "sketch: the image is too large (" + std::to_string(d.width()) + "x" +
                                std::to_string(d.height()) + ")");
      cv::Mat bgra;
      if (!d.next(bgra)) throw ApiError(422, "sketch: the GIF has no frames");
      return bgra.clone();
    }
    return loadImageFromMemory(std::move(bytes), "sketch", limits).bgra;
  } catch (const InputError& e) {
    throw ApiError(422, oneLine(e.what()));
  } catch (const cv::Exception& e) {
    throw ApiError(422, "sketch: cannot decode the image (" + oneLine(e.err) + ")");
  } catch (const std::bad_alloc&) {
    throw ApiError(422, "sketch: the image is too large to decode");
  }
}

/// Decodes the uploaded sketch in a child process (`sketchanim convert`) and
/// leaves it as the PNG `out`: a decoder that crashes or runs away on a
/// hostile file takes down the child, never the server. Throws ApiError 422
/// with the child's one-line reason, 404 when the project folder vanished.
void convertInChild(const std::string& exe, const std::string& bytes, const std::string& type,
                    const fs::path& dir, const fs::path& out, long memoryMb) {
  const std::string tag = randomId();
  const fs::path in = dir / (".upload-" + tag + "." + type);
  const fs::path err = dir / (".convert-" + tag + ".err");
  const fs::path log = dir / (".convert-" + tag + ".out");
  struct Cleanup {
    std::vector<fs::path> files;
    ~Cleanup() {
      std::error_code ec;
      for (const auto& f : files) fs::remove(f, ec);
    }
  } cleanup{{in, err, log}};
  {
    std::ofstream f(in, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!f.flush()) throw ApiError(404, "the project was deleted during the upload");
  }
  ChildSpec spec;
  spec.argv = {exe, "convert", "--image", in.string(), "--out", out.string()};
  spec.stdoutPath = log.string();
  spec.stderrPath = err.string();
  spec.memoryMb = memoryMb;
  spec.cpuSeconds = 60;
  pid_t pid = -1;
  try {
    pid = spawnChild(spec);
  } catch (const std::exception& e) {
    throw ApiError(500, std::string("cannot start the image decoder: ") + e.what());
  }
  // A decode takes well under a second; a child still running after a minute
  // of wall time (e.g. stopped) is killed.
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  int status = 0;
  for (;;) {
    pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) break;
    if (Clock::now() > deadline) {
      killChildGroup(pid);
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      throw ApiError(422, "sketch: decoding the image took too long");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  std::error_code ec;
  fs::remove(out, ec);
  std::string reason;
  for (const auto& l : lines(readTail(err, 16u << 10)))
    if (l.rfind("error: ", 0) == 0) reason = l.substr(7);
  replaceAll(reason, in.string(), "sketch");
  if (!reason.empty()) throw ApiError(422, oneLine(reason));
  if (WIFSIGNALED(status))
    throw ApiError(422, "sketch: the image decoder crashed on this file (signal " +
                            std::to_string(WTERMSIG(status)) + "); it is not an image we can read");
  throw ApiError(422, "sketch: cannot decode the image (decoder exit code " +
                          std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
}

}  // namespace

// ------------------------------------------------------------ life cycle --

Studio::Studio(StudioOptions options) : opt_(std::move(options)) {
  opt_.jobs = std::max(1, opt_.jobs);
}

Studio::~Studio() { stop(); }

void Studio::start() {
  std::lock_guard lk(m_);
  if (started_) return;
  started_ = true;
  for (int i = 0; i < opt_.jobs; ++i) workers_.emplace_back([this] { workerLoop(); });
  janitor_ = std::thread([this] { janitorLoop(); });
}

void Studio::stop() {
  {
    std::lock_guard lk(m_);
    if (stopping_) return;
    stopping_ = true;
    while (!queue_.empty()) {
      auto j = queue_.front();
      queue_.pop_front();
      finishJob(*j, j->proj.get(), false, "the server is stopping");
    }
    for (auto& [id, j] : jobs_)
      if (j->state == JobState::Running) {
        j->cancelRequested = true;
        j->cancelReason = "the server is stopping";
        killChildGroup(j->pid);
      }
  }
  queueCv_.notify_all();
  janitorCv_.notify_all();
  doneCv_.notify_all();
  for (auto& t : workers_)
    if (t.joinable()) t.join();
  if (janitor_.joinable()) janitor_.join();
  {
    std::lock_guard lk(m_);
    for (auto& [id, p] : projects_) trash(p->dir);
    projects_.clear();
    jobs_.clear();
  }
  emptyTrash();
}

void Studio::log(const std::string& line) const {
  if (opt_.verbose) std::fprintf(stderr, "%s\n", line.c_str());
}

void Studio::trash(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  fs::path aside = opt_.workdir / (".trash-" + randomId());
  fs::rename(path, aside, ec);
  trash_.push_back(ec ? path : aside);
}

void Studio::emptyTrash() {
  std::vector<fs::path> t;
  {
    std::lock_guard lk(m_);
    t.swap(trash_);
  }
  for (const auto& p : t) {
    std::error_code ec;
    fs::remove_all(p, ec);
  }
}

// -------------------------------------------------------------- projects --

std::shared_ptr<Studio::Project> Studio::findProject(const std::string& id) {
  auto it = projects_.find(id);
  if (it == projects_.end()) throw ApiError(404, "no project " + id.substr(0, 64) + " (it may have expired)");
  it->second->lastUsed = Clock::now();
  return it->second;
}

json Studio::createProject() {
  std::lock_guard lk(m_);
  if (stopping_) throw ApiError(503, "the server is stopping");
  if (static_cast<int>(projects_.size()) >= opt_.maxProjects)
    throw ApiError(503, "too many projects (" + std::to_string(opt_.maxProjects) +
                            "); delete one, wait for idle ones to expire, or raise --max-projects");
  auto p = std::make_shared<Project>();
  p->id = randomId();
  p->dir = opt_.workdir / p->id;
  std::error_code ec;
  fs::create_directories(p->dir / "jobs", ec);
  if (ec) throw ApiError(500, "cannot create the project folder: " + ec.message());
  p->lastUsed = Clock::now();
  projects_[p->id] = p;
  return {{"id", p->id}};
}

json Studio::project(const std::string& id) {
  std::lock_guard lk(m_);
  return projectJson(*findProject(id));
}

json Studio::projectJson(const Project& p) const {
  json j;
  j["id"] = p.id;
  j["sketch"] = p.hasSketch ? json{{"width", p.sketchW}, {"height", p.sketchH}, {"type", p.sketchType}} : json(nullptr);
  if (p.videoType.empty()) {
    j["video"] = nullptr;
  } else {
    json v = {{"state", std::string(videoStateName(p.videoState))}, {"type", p.videoType},   {"width", p.videoW},
              {"height", p.videoH},    {"fps", p.videoFps},     {"frames", p.videoFrames},
              {"totalFrames", p.videoTotalFrames}, {"warning", p.videoWarning}, {"job", p.videoJob}};
    if (p.videoState == VideoState::Failed) v["error"] = p.videoError;
    j["video"] = v;
  }
  j["restFrame"] = p.restFrame;
  j["skeleton"] = p.skeleton;
  j["sketchSkeleton"] = p.sketchSkeleton;
  j["jobs"] = p.jobs;
  json results = json::array();
  for (const auto& name : resultNames())
    if (fileExists(p.dir / "results" / name)) results.push_back(name);
  j["results"] = results;
  return j;
}

void Studio::deleteProject(const std::string& id) {
  {
    std::unique_lock lk(m_);
    auto p = findProject(id);
    projects_.erase(id);
    for (const auto& jid : p->jobs)
      if (auto it = jobs_.find(jid); it != jobs_.end()) cancelLocked(*it->second, "the project was deleted");
    doneCv_.wait_for(lk, std::chrono::seconds(10), [&] { return p->activeJobs == 0; });
    for (const auto& jid : p->jobs) jobs_.erase(jid);
    trash(p->dir);
  }
  emptyTrash();
}

void Studio::clearResults(Project& p) { trash(p.dir / "results"); }

void Studio::clearSketchSkeleton(Project& p) {
  p.sketchSkeleton = nullptr;
  std::error_code ec;
  fs::remove(p.dir / "sketch_skeleton.json", ec);
  ++p.gens.sketchSkeleton;
}

// --------------------------------------------------------------- uploads --

json Studio::putSketch(const std::string& id, std::string bytes) {
  if (bytes.size() > opt_.maxImageBytes)
    throw ApiError(413, "the image is larger than " + std::to_string(opt_.maxImageBytes >> 20) +
                            " MB (raise the limit with --max-image-mb)");
  const std::string type = sniffImage(std::string_view(bytes).substr(0, 64));
  if (type.empty())
    throw ApiError(415, "sketch: not an image we accept (PNG, JPEG, BMP, WebP or GIF), judged by its content");
  fs::path dir;
  {
    std::lock_guard lk(m_);
    dir = findProject(id)->dir;
  }
  const fs::path part = dir / (".sketch-" + randomId() + ".png");
  int width = 0, height = 0;
  if (opt_.decodeInChild) {
    convertInChild(opt_.executable, bytes, type, dir, part, opt_.jobMemoryMb);
    try {
      ImageHeader h = readImageHeader(part.string());
      width = h.width;
      height = h.height;
    } catch (const InputError&) {
      std::error_code ec;
      fs::remove(part, ec);
      throw ApiError(404, "no project " + id + " (it was deleted during the upload)");
    }
  } else {
    cv::Mat bgra = decodeSketch(std::move(bytes), type);
    width = bgra.cols;
    height = bgra.rows;
    if (width >= 16 && height >= 16) {
      try {
        writePng(part.string(), bgra);
      } catch (const InputError&) {
        std::error_code ec;
        fs::remove(part, ec);
        throw ApiError(404, "no project " + id + " (it was deleted during the upload)");
      }
    }
  }
  if (width < 16 || height < 16) {
    std::error_code ec;
    fs::remove(part, ec);
    throw ApiError(422, "sketch: the image is too small to animate (" + std::to_string(width) + "x" +
                            std::to_string(height) + ", need at least 16x16)");
  }
  {
    std::lock_guard lk(m_);
    std::shared_ptr<Project> p;
    try {
      p = findProject(id);
    } catch (const ApiError&) {
      std::error_code ec;
      fs::remove(part, ec);
      throw;
    }
    std::error_code ec;
    fs::rename(part, p->dir / "sketch.png", ec);
    if (ec) throw ApiError(500, "cannot store the sketch: " + ec.message());
    p->hasSketch = true;
    p->sketchW = width;
    p->sketchH = height;
    p->sketchType = type;
    ++p->gens.sketch;
    clearSketchSkeleton(*p);
    clearResults(*p);
  }
  emptyTrash();
  return {{"width", width}, {"height", height}, {"type", type}};
}

std::string Studio::videoUploadPath(const std::string& id) {
  std::lock_guard lk(m_);
  return (findProject(id)->dir / (".upload-" + randomId() + ".part")).string();
}

json Studio::putVideo(const std::string& id, const std::string& uploadPath, const std::string& type) {
  std::string jobId;
  {
    std::lock_guard lk(m_);
    auto removeUpload = [&] {
      std::error_code ec;
      fs::remove(uploadPath, ec);
    };
    std::shared_ptr<Project> p;
    try {
      p = findProject(id);
    } catch (const ApiError&) {
      removeUpload();
      throw;
    }
    if (static_cast<int>(queue_.size()) >= opt_.maxQueued) {
      removeUpload();
      throw ApiError(503, "the job queue is full (" + std::to_string(queue_.size()) + " jobs waiting); try again later");
    }
    if (auto it = jobs_.find(p->videoJob); it != jobs_.end())
      cancelLocked(*it->second, "a newer video was uploaded");
    if (!p->videoType.empty()) trash(p->videoPath());
    std::error_code ec;
    const fs::path target = p->dir / ("video." + type);
    fs::rename(uploadPath, target, ec);
    if (ec) {
      removeUpload();
      throw ApiError(500, "cannot store the video: " + ec.message());
    }
    p->videoType = type;
    p->videoState = VideoState::Queued;
    p->videoError.clear();
    p->videoWarning.clear();
    p->videoW = p->videoH = p->videoFrames = p->videoTotalFrames = 0;
    p->videoFps = 0;
    p->restFrame = 0;
    trash(p->dir / "frames");
    p->skeleton = nullptr;
    fs::remove(p->dir / "skeleton.json", ec);
    ++p->gens.video;
    ++p->gens.skeleton;
    clearSketchSkeleton(*p);
    clearResults(*p);
    auto job = enqueue(*p, JobKind::Frames, json::object());
    p->videoJob = job->id;
    jobId = job->id;
  }
  emptyTrash();
  return {{"job", jobId}};
}

// ------------------------------------------------------------- skeletons --

json Studio::putSkeleton(const std::string& id, const json& body) {
  if (!body.is_object() || !body.contains("skeleton"))
    throw ApiError(400, "the body must be {\"restFrame\": N, \"skeleton\": {skeleton JSON}}");
  int restFrame = 0;
  if (body.contains("restFrame") && !body["restFrame"].is_null()) {
    if (!body["restFrame"].is_number_integer()) throw ApiError(400, "restFrame must be an integer frame number");
    auto v = body["restFrame"].get<long long>();
    if (v < 0 || v > 1000000) throw ApiError(422, "restFrame " + std::to_string(v) + " is not a frame of the video");
    restFrame = static_cast<int>(v);
  }
  Skeleton s = parseSkeletonValue(body["skeleton"], "skeleton");
  json response;
  {
    std::lock_guard lk(m_);
    auto p = findProject(id);
    if (p->videoType.empty() || p->videoState != VideoState::Ready)
      throw ApiError(409, "the skeleton needs the video first: upload it and wait for its frames job");
    if (restFrame >= p->videoFrames || !fileExists(p->dir / "frames" / frameName(restFrame)))
      throw ApiError(422, "restFrame " + std::to_string(restFrame) + " is not a frame of the video (it has " +
                              std::to_string(p->videoFrames) + " frames, numbered from 0)");
    if (std::string why = jointOutsideImage(s, p->videoW, p->videoH); !why.empty())
      throw ApiError(422, "skeleton: " + why + " of the video frame (" + std::to_string(p->videoW) + "x" +
                              std::to_string(p->videoH) + ")");
    try {
      writeSkeleton((p->dir / "skeleton.json").string(), s);
    } catch (const InputError&) {
      throw ApiError(500, "cannot store the skeleton");
    }
    p->skeleton = skeletonJsonOf(s);
    p->restFrame = restFrame;
    ++p->gens.skeleton;
    clearSketchSkeleton(*p);
    clearResults(*p);
    response = {{"joints", s.jointCount()}, {"bones", s.boneCount()}, {"root", chooseRoot(s)},
                {"warnings", skeletonWarnings(s)}};
  }
  emptyTrash();
  return response;
}

json Studio::putSketchSkeleton(const std::string& id, const json& body) {
  Skeleton s = parseSkeletonValue(body, "sketch skeleton");
  std::lock_guard lk(m_);
  auto p = findProject(id);
  if (!p->hasSketch || p->skeleton.is_null())
    throw ApiError(409, "the sketch skeleton needs the sketch and the video skeleton first");
  Skeleton video = parseSkeletonJson(p->skeleton.dump(), "skeleton");
  if (s.jointCount() != video.jointCount() || s.bones != video.bones)
    throw ApiError(422, "sketch skeleton: must have the same joints and bones as the video skeleton (" +
                            std::to_string(video.jointCount()) + " joints, " + std::to_string(video.boneCount()) +
                            " bones, in the same order)");
  if (std::string why = jointOutsideImage(s, p->sketchW, p->sketchH); !why.empty())
    throw ApiError(422, "sketch skeleton: " + why + " of the sketch (" + std::to_string(p->sketchW) + "x" +
                            std::to_string(p->sketchH) + ")");
  try {
    writeSkeleton((p->dir / "sketch_skeleton.json").string(), s);
  } catch (const InputError&) {
    throw ApiError(500, "cannot store the sketch skeleton");
  }
  p->sketchSkeleton = skeletonJsonOf(s);
  ++p->gens.sketchSkeleton;
  return {{"joints", s.jointCount()}, {"bones", s.boneCount()}, {"warnings", skeletonWarnings(s)}};
}

// ------------------------------------------------------------------ jobs --

namespace {
void requireMappable(const std::string& what, bool sketch, bool video, bool skeleton) {
  std::vector<std::string> missing;
  if (!sketch) missing.push_back("a sketch");
  if (!video) missing.push_back("a video (with its frames job done)");
  if (!skeleton) missing.push_back("a skeleton");
  if (missing.empty()) return;
  std::string list;
  for (std::size_t i = 0; i < missing.size(); ++i)
    list += (i == 0 ? "" : i + 1 == missing.size() ? " and " : ", ") + missing[i];
  throw ApiError(409, what + " needs " + list + " first");
}
}  // namespace

json Studio::startMap(const std::string& id) {
  std::lock_guard lk(m_);
  auto p = findProject(id);
  requireMappable("map", p->hasSketch, p->videoState == VideoState::Ready, !p->skeleton.is_null());
  return {{"job", enqueue(*p, JobKind::Map, json::object())->id}};
}

json Studio::startAnimate(const std::string& id, const json& body) {
  if (!body.is_object()) throw ApiError(400, "the options must be a JSON object");
  json o = json::object();
  auto has = [&](const char* k) { return body.contains(k) && !body[k].is_null(); };
  if (has("tracker")) {
    if (!body["tracker"].is_string() || (body["tracker"] != "best" && body["tracker"] != "fast"))
      throw ApiError(400, "tracker must be \"best\" or \"fast\"");
    o["tracker"] = body["tracker"];
  }
  if (has("size")) {
    if (!body["size"].is_number_integer()) throw ApiError(400, "size must be an integer (0 = default)");
    auto v = body["size"].get<long long>();
    if (v != 0 && (v < 16 || v > 4096)) throw ApiError(400, "size must be 0 or 16..4096");
    o["size"] = v;
  }
  if (has("fps")) {
    if (!body["fps"].is_number()) throw ApiError(400, "fps must be a number (0 = the video's)");
    double v = body["fps"].get<double>();
    if (!(v >= 0 && v <= 240)) throw ApiError(400, "fps must be 0..240");
    o["fps"] = v;
  }
  if (has("background")) {
    static const std::regex colour("#[0-9a-fA-F]{6}|[a-z]{1,20}");
    if (!body["background"].is_string() || !std::regex_match(body["background"].get<std::string>(), colour))
      throw ApiError(400, "background must be #rrggbb, white, transparent or a colour name");
    o["background"] = body["background"];
  }
  if (has("scaleBones")) {
    if (!body["scaleBones"].is_boolean()) throw ApiError(400, "scaleBones must be true or false");
    o["scaleBones"] = body["scaleBones"];
  }
  std::lock_guard lk(m_);
  auto p = findProject(id);
  requireMappable("animate", p->hasSketch, p->videoState == VideoState::Ready, !p->skeleton.is_null());
  return {{"job", enqueue(*p, JobKind::Animate, o)->id}};
}

std::shared_ptr<Studio::Job> Studio::enqueue(Project& p, JobKind kind, json options) {
  if (stopping_) throw ApiError(503, "the server is stopping");
  if (static_cast<int>(queue_.size()) >= opt_.maxQueued)
    throw ApiError(503, "the job queue is full (" + std::to_string(queue_.size()) + " jobs waiting); try again later");
  auto j = std::make_shared<Job>();
  j->id = randomId();
  j->project = p.id;
  j->proj = projects_.at(p.id);
  j->kind = kind;
  j->options = std::move(options);
  j->dir = p.dir / "jobs" / j->id;
  std::error_code ec;
  fs::create_directories(j->dir, ec);
  if (ec) throw ApiError(500, "cannot create the job folder: " + ec.message());
  jobs_[j->id] = j;
  p.jobs.push_back(j->id);
  ++p.activeJobs;
  queue_.push_back(j);
  queueCv_.notify_one();
  forgetOldJobs(p);
  return j;
}

void Studio::forgetOldJobs(Project& p) {
  while (static_cast<int>(p.jobs.size()) > opt_.maxJobsPerProject) {
    auto old = std::find_if(p.jobs.begin(), p.jobs.end(), [&](const std::string& jid) {
      auto it = jobs_.find(jid);
      return it == jobs_.end() || it->second->state == JobState::Done || it->second->state == JobState::Failed;
    });
    if (old == p.jobs.end()) return;
    if (auto it = jobs_.find(*old); it != jobs_.end()) {
      trash(it->second->dir);
      jobs_.erase(it);
    }
    p.jobs.erase(old);
  }
}

void Studio::cancelLocked(Job& j, const std::string& reason) {
  if (j.state == JobState::Queued) {
    auto it = std::find_if(queue_.begin(), queue_.end(), [&](const auto& q) { return q.get() == &j; });
    if (it != queue_.end()) queue_.erase(it);
    finishJob(j, j.proj.get(), false, reason);
  } else if (j.state == JobState::Running) {
    if (!j.cancelRequested) {
      j.cancelRequested = true;
      j.cancelReason = reason;
    }
    killChildGroup(j.pid);
  }
}

void Studio::cancelJob(const std::string& jobId) {
  std::lock_guard lk(m_);
  auto it = jobs_.find(jobId);
  if (it == jobs_.end()) throw ApiError(404, "no job " + jobId.substr(0, 64));
  if (it->second->proj) it->second->proj->lastUsed = Clock::now();
  cancelLocked(*it->second, "cancelled");
}

void Studio::finishJob(Job& j, Project* p, bool ok, const std::string& error) {
  j.state = ok ? JobState::Done : JobState::Failed;
  j.error = ok ? "" : error;
  j.ended = Clock::now();
  if (!j.hasStarted) j.started = j.ended;
  if (p) {
    --p->activeJobs;
    if (j.kind == JobKind::Frames && p->videoJob == j.id && !ok) {
      p->videoState = VideoState::Failed;
      p->videoError = error;
    }
  }
  doneCv_.notify_all();
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(j.ended - j.started).count();
  log("job " + j.id + " (" + std::string(jobKindName(j.kind)) + ") " + std::string(jobStateName(j.state)) +
      (ok ? "" : ": " + error) + " after " + std::to_string(ms) + " ms");
}

json Studio::jobJson(const Job& j) const {
  json out = {{"id", j.id},
              {"project", j.project},
              {"kind", std::string(jobKindName(j.kind))},
              {"state", std::string(jobStateName(j.state))}};
  int position = 0;
  if (j.state == JobState::Queued)
    for (const auto& q : queue_) {
      if (q.get() == &j) break;
      ++position;
    }
  out["queuePosition"] = position;
  long long elapsed = 0;
  if (j.hasStarted) {
    auto end = (j.state == JobState::Running) ? Clock::now() : j.ended;
    elapsed = std::chrono::duration_cast<std::chrono::milliseconds>(end - j.started).count();
  }
  out["elapsedMs"] = elapsed;
  out["error"] = j.error;
  out["warnings"] = j.warnings;
  out["result"] = j.result;
  return out;
}

json Studio::job(const std::string& jobId) {
  json out;
  fs::path progress;
  {
    std::lock_guard lk(m_);
    auto it = jobs_.find(jobId);
    if (it == jobs_.end()) throw ApiError(404, "no job " + jobId.substr(0, 64));
    if (it->second->proj) it->second->proj->lastUsed = Clock::now();
    out = jobJson(*it->second);
    progress = it->second->dir / "progress.txt";
  }
  out["stages"] = stagesFromProgress(progress);
  return out;
}

// ------------------------------------------------------------- the workers --

void Studio::workerLoop() {
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock lk(m_);
      queueCv_.wait(lk, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = queue_.front();
      queue_.pop_front();
    }
    try {
      runJob(job);
    } catch (const std::exception& e) {
      std::lock_guard lk(m_);
      if (job->state == JobState::Queued || job->state == JobState::Running)
        finishJob(*job, job->proj.get(), false, e.what());
    }
  }
}

namespace {

std::string scrubbed(std::string line, const std::vector<std::pair<std::string, std::string>>& scrub) {
  for (const auto& [from, to] : scrub) replaceAll(line, from, to);
  return oneLine(line);
}

}  // namespace

void Studio::runJob(const std::shared_ptr<Job>& job) {
  std::vector<std::string> argv;
  const fs::path in = job->dir / "in", out = job->dir / "out";
  const fs::path progress = job->dir / "progress.txt";
  {
    std::lock_guard lk(m_);
    if (job->state != JobState::Queued) return;
    Project& p = *job->proj;
    job->state = JobState::Running;
    job->hasStarted = true;
    job->started = Clock::now();
    job->gens = p.gens;
    job->hadSketchSkeleton = !p.sketchSkeleton.is_null();
    if (job->kind == JobKind::Frames && p.videoJob == job->id) p.videoState = VideoState::Running;
    try {
      fs::create_directories(in);
      fs::create_directories(out);
      argv = {opt_.executable, "--progress-file", progress.string(), std::string(jobKindName(job->kind))};
      const std::string video = (in / ("video." + p.videoType)).string();
      job->scrub = {{video, "video"},
                    {(in / "sketch.png").string(), "sketch"},
                    {(in / "sketch_skeleton.json").string(), "sketch skeleton"},
                    {(in / "skeleton.json").string(), "skeleton"},
                    {(in / "frame.jpg").string(), "frame " + std::to_string(p.restFrame) + " of the video"},
                    {(out / "results").string() + "/", ""},
                    {(out / "preview").string(), "preview"},
                    {out.string() + "/", ""},
                    {job->dir.string() + "/", ""},
                    {p.dir.string() + "/", ""},
                    {opt_.workdir.string() + "/", ""},
                    {opt_.executable, "sketchanim"}};
      if (job->kind == JobKind::Frames) {
        if (p.videoType.empty() || p.videoJob != job->id) throw std::runtime_error("a newer video was uploaded");
        linkOrCopy(p.videoPath(), video);
        argv.insert(argv.end(), {"--video", video, "--out", (job->dir / "frames").string(), "--max-frames",
                                 std::to_string(opt_.maxFrames)});
      } else {
        if (!p.hasSketch || p.videoState != VideoState::Ready || p.skeleton.is_null())
          throw std::runtime_error("the project changed before the job started (sketch, video or skeleton missing)");
        linkOrCopy(p.dir / "sketch.png", in / "sketch.png");
        linkOrCopy(p.dir / "skeleton.json", in / "skeleton.json");
        if (job->kind == JobKind::Map) {
          linkOrCopy(p.dir / "frames" / frameName(p.restFrame), in / "frame.jpg");
          argv.insert(argv.end(), {"--sketch", (in / "sketch.png").string(), "--frame", (in / "frame.jpg").string(),
                                   "--skeleton", (in / "skeleton.json").string(), "--out",
                                   (out / "sketch_skeleton.json").string()});
        } else {
          linkOrCopy(p.videoPath(), video);
          const fs::path res = out / "results";
          fs::create_directories(res);
          argv.insert(argv.end(), {"--sketch", (in / "sketch.png").string(), "--video", video, "--skeleton",
                                   (in / "skeleton.json").string(), "--start", std::to_string(p.restFrame)});
          for (const char* name : {"animation.mp4", "animation.gif", "animation.webm"})
            argv.insert(argv.end(), {"--out", (res / name).string()});
          argv.insert(argv.end(), {"--out", (out / "png").string()});
          if (job->hadSketchSkeleton) {
            linkOrCopy(p.dir / "sketch_skeleton.json", in / "sketch_skeleton.json");
            argv.insert(argv.end(), {"--sketch-skeleton", (in / "sketch_skeleton.json").string()});
          }
          const json& o = job->options;
          argv.insert(argv.end(), {"--tracker", o.value("tracker", std::string("best"))});
          if (o.value("size", 0LL) > 0) argv.insert(argv.end(), {"--size", std::to_string(o.value("size", 0LL))});
          if (o.value("fps", 0.0) > 0) {
            std::ostringstream f;
            f.precision(10);
            f << o.value("fps", 0.0);
            argv.insert(argv.end(), {"--fps", f.str()});
          }
          if (o.contains("background")) argv.insert(argv.end(), {"--background", o["background"].get<std::string>()});
          argv.insert(argv.end(), {"--scale-bones", o.value("scaleBones", true) ? "on" : "off"});
          argv.insert(argv.end(), {"--report", (res / "report.json").string(), "--preview", (out / "preview").string()});
        }
      }
    } catch (const std::exception& e) {
      finishJob(*job, &p, false, scrubbed(e.what(), job->scrub));
      return;
    }
  }
  log("job " + job->id + " (" + std::string(jobKindName(job->kind)) + ") started");

  ChildSpec spec;
  spec.argv = argv;
  spec.stdoutPath = (job->dir / "stdout.txt").string();
  spec.stderrPath = (job->dir / "stderr.txt").string();
  spec.memoryMb = opt_.jobMemoryMb;
  spec.cpuSeconds = opt_.jobTimeoutSeconds > 0 ? opt_.jobTimeoutSeconds + 10 : 0;
  pid_t pid = -1;
  try {
    pid = spawnChild(spec);
  } catch (const std::exception& e) {
    std::lock_guard lk(m_);
    finishJob(*job, job->proj.get(), false, e.what());
    return;
  }
  {
    std::lock_guard lk(m_);
    job->pid = pid;
    if (job->cancelRequested || stopping_) killChildGroup(pid);
  }

  // Wait for the exit without reaping (WNOWAIT), so that the process group
  // id stays ours while we kill what the job left behind (e.g. an ffmpeg).
  bool timedOut = false;
  for (;;) {
    siginfo_t info{};
    int r = ::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT);
    if (r == 0 && info.si_pid == pid) break;
    if (r != 0 && errno != EINTR) break;
    std::unique_lock lk(m_);
    if (!timedOut && opt_.jobTimeoutSeconds > 0 &&
        Clock::now() - job->started > std::chrono::seconds(opt_.jobTimeoutSeconds)) {
      timedOut = true;
      killChildGroup(pid);
    }
    doneCv_.wait_for(lk, std::chrono::milliseconds(40));
  }
  ::kill(-pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }

  std::string error;
  bool ok = false;
  std::vector<std::string> warnings;
  const std::string err = readTail(job->dir / "stderr.txt", 64u << 10);
  std::string lastLine;
  for (const auto& l : lines(err)) {
    if (l.rfind("warning: ", 0) == 0 && warnings.size() < 20) warnings.push_back(scrubbed(l.substr(9), job->scrub));
    if (l.rfind("error: ", 0) == 0) error = scrubbed(l.substr(7), job->scrub);
    if (l.find_first_not_of(" \t") != std::string::npos) lastLine = l;
  }
  bool cancelled = false;
  std::string cancelReason;
  {
    std::lock_guard lk(m_);
    job->pid = 0;
    cancelled = job->cancelRequested || stopping_;
    cancelReason = job->cancelRequested ? job->cancelReason : "the server is stopping";
    job->warnings = warnings;
  }
  if (cancelled) {
    error = cancelReason;
  } else if (timedOut) {
    error = "the job ran longer than " + std::to_string(opt_.jobTimeoutSeconds) +
            " s (--job-timeout) and was stopped";
  } else if (WIFSIGNALED(status)) {
    int sig = WTERMSIG(status);
    if (sig == SIGXCPU)
      error = "the job used more CPU time than its limit (--job-timeout) and was stopped";
    else
      error = "the job crashed (signal " + std::to_string(sig) + ")";
  } else if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    ok = true;
  } else if (error.empty()) {
    // No "error: " line: e.g. the loader could not map a library under --job-memory-mb.
    error = "the job failed (exit code " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")";
    if (!lastLine.empty()) error += ": " + scrubbed(lastLine.substr(0, 300), job->scrub);
  }

  // Read the results back (our own files only, no lock needed).
  json frameInfo, mapped;
  std::vector<std::string> resultList;
  if (ok) {
    try {
      if (job->kind == JobKind::Frames) {
        frameInfo = json::parse(readTextFile((job->dir / "frames" / "info.json").string(), 1u << 20));
        if (!fileExists(job->dir / "frames" / frameName(0))) throw std::runtime_error("the frames job wrote no frames");
      } else if (job->kind == JobKind::Map) {
        mapped = skeletonJsonOf(readSkeleton((out / "sketch_skeleton.json").string()));
      } else {
        const fs::path res = out / "results", preview = out / "preview";
        for (const char* name : {"preview.json", "texture.png", "tracks.json", "sketch_skeleton.json",
                                 "video_skeleton.json"}) {
          std::error_code ec;
          if (fileExists(preview / name)) fs::rename(preview / name, res / name, ec);
        }
        std::vector<ZipEntry> entries;
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(out / "png", ec))
          if (e.path().extension() == ".png") entries.push_back({e.path().filename().string(), e.path().string()});
        std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
        if (!entries.empty()) writeStoredZip((res / "frames.zip").string(), entries);
        for (const auto& name : resultNames())
          if (fileExists(res / name)) resultList.push_back(name);
      }
    } catch (const std::exception& e) {
      ok = false;
      error = "cannot read the job's results: " + scrubbed(e.what(), job->scrub);
    }
  }

  {
    std::lock_guard lk(m_);
    Project& p = *job->proj;
    const auto found = projects_.find(p.id);
    const bool alive = found != projects_.end() && found->second == job->proj;
    const Gens& g = job->gens;
    bool fresh = alive && g.video == p.gens.video;
    if (job->kind != JobKind::Frames) fresh = fresh && g.sketch == p.gens.sketch && g.skeleton == p.gens.skeleton;
    if (job->kind == JobKind::Map) fresh = fresh && g.sketchSkeleton == p.gens.sketchSkeleton;
    if (ok && !fresh) {
      job->warnings.push_back("the project changed while the job ran; its results were not kept");
    } else if (ok) {
      try {
        if (job->kind == JobKind::Frames) {
          trash(p.dir / "frames");
          fs::rename(job->dir / "frames", p.dir / "frames");
          p.videoW = frameInfo.value("width", 0);
          p.videoH = frameInfo.value("height", 0);
          p.videoFps = frameInfo.value("fps", 0.0);
          p.videoTotalFrames = frameInfo.value("frames", 0);
          p.videoFrames = frameInfo.value("written", p.videoTotalFrames);
          p.videoWarning = scrubbed(frameInfo.value("warning", std::string()), job->scrub);
          p.videoState = VideoState::Ready;
        } else if (job->kind == JobKind::Map) {
          writeSkeleton((p.dir / "sketch_skeleton.json").string(), parseSkeletonJson(mapped.dump(), "mapped"));
          p.sketchSkeleton = mapped;
          ++p.gens.sketchSkeleton;
          job->result = mapped;
        } else {
          trash(p.dir / "results");
          fs::rename(out / "results", p.dir / "results");
          if (!job->hadSketchSkeleton && p.sketchSkeleton.is_null() && g.sketchSkeleton == p.gens.sketchSkeleton &&
              fileExists(p.dir / "results" / "sketch_skeleton.json")) {
            Skeleton ks = readSkeleton((p.dir / "results" / "sketch_skeleton.json").string());
            writeSkeleton((p.dir / "sketch_skeleton.json").string(), ks);
            p.sketchSkeleton = skeletonJsonOf(ks);
            ++p.gens.sketchSkeleton;
          }
          job->result = {{"results", resultList}};
        }
      } catch (const std::exception& e) {
        ok = false;
        error = "cannot store the job's results: " + scrubbed(e.what(), job->scrub);
      }
    }
    if (job->kind == JobKind::Frames && !ok && p.videoJob == job->id) p.videoState = VideoState::Failed;
    finishJob(*job, &p, ok, error);
    // The inputs were hard links (the video may be large); outputs were moved or are stale.
    trash(in);
    trash(out);
    trash(job->dir / "frames");
  }
  emptyTrash();
}

// ------------------------------------------------------------ the janitor --

void Studio::janitorLoop() {
  const auto interval = std::chrono::seconds(std::clamp(opt_.ttlSeconds / 4, 1, 30));
  std::unique_lock lk(m_);
  while (!stopping_) {
    janitorCv_.wait_for(lk, interval);
    if (stopping_) break;
    const auto now = Clock::now();
    for (auto it = projects_.begin(); it != projects_.end();) {
      Project& p = *it->second;
      if (p.activeJobs == 0 && now - p.lastUsed > std::chrono::seconds(opt_.ttlSeconds)) {
        for (const auto& jid : p.jobs) jobs_.erase(jid);
        trash(p.dir);
        log("project " + p.id + " expired");
        it = projects_.erase(it);
      } else {
        ++it;
      }
    }
    lk.unlock();
    emptyTrash();
    lk.lock();
  }
}

// ------------------------------------------------------------- downloads --

const std::vector<std::string>& Studio::resultNames() {
  static const std::vector<std::string> names{"animation.mp4",        "animation.gif",       "animation.webm",
                                              "frames.zip",           "sketch_skeleton.json", "video_skeleton.json",
                                              "tracks.json",          "report.json",          "preview.json",
                                              "texture.png"};
  return names;
}

std::string Studio::sketchFile(const std::string& id) {
  std::lock_guard lk(m_);
  auto p = findProject(id);
  if (!p->hasSketch) throw ApiError(404, "the project has no sketch yet");
  return (p->dir / "sketch.png").string();
}

std::string Studio::frameFile(const std::string& id, long n) {
  std::lock_guard lk(m_);
  auto p = findProject(id);
  if (p->videoState != VideoState::Ready) throw ApiError(404, "the project has no decoded video yet");
  if (n < 0 || n >= p->videoFrames)
    throw ApiError(404, "no frame " + std::to_string(n) + " (the video has " + std::to_string(p->videoFrames) +
                            " frames, numbered from 0)");
  return (p->dir / "frames" / frameName(static_cast<int>(n))).string();
}

std::string Studio::resultFile(const std::string& id, const std::string& name) {
  std::lock_guard lk(m_);
  auto p = findProject(id);
  const auto& names = resultNames();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw ApiError(404, "no result named that (results: animation.mp4, animation.gif, animation.webm, frames.zip, "
                        "sketch_skeleton.json, video_skeleton.json, tracks.json, report.json, preview.json, "
                        "texture.png)");
  fs::path file = p->dir / "results" / name;
  if (!fileExists(file)) throw ApiError(404, name + " does not exist yet (run animate)");
  return file.string();
}

}  // namespace sketchanim::app::studio
