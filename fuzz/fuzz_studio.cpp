// libFuzzer target: the studio's API request handling (issue 8, item 3).
// The input is a sequence of API calls with their bodies (picked by
// FuzzedDataProvider), applied to one Studio, exactly what the HTTP handlers
// call after routing: create/get/delete projects, sketch uploads (arbitrary
// bytes through content sniffing and the image loader), skeleton and sketch
// skeleton PUTs (arbitrary JSON), map/animate requests with arbitrary
// options, job lookups and cancels, result and frame names (arbitrary
// strings, e.g. "../x"). The workers are not started, so no child process
// runs; jobs stay queued until their project is deleted. An ApiError (a
// 4xx/5xx answer) is the expected outcome of bad input; any other exception
// would be a 500 from the server and counts as a finding, as does a crash or
// a sanitizer report.
#include <fuzzer/FuzzedDataProvider.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "studio/studio_state.h"

using sketchanim::app::studio::ApiError;
using sketchanim::app::studio::Studio;
using json = nlohmann::json;

namespace {

std::filesystem::path& workdir() {
  static std::filesystem::path dir;
  return dir;
}

void removeWorkdir() {
  std::error_code ec;
  if (!workdir().empty()) std::filesystem::remove_all(workdir(), ec);
}

Studio& studio() {
  static Studio* s = [] {
    // Every input creates and deletes project folders: on a RAM disk when
    // there is one (several times the executions per second).
    char shm[] = "/dev/shm/fuzz_studio_XXXXXX";
    char tmp[] = "/tmp/fuzz_studio_XXXXXX";
    char* tmpl = ::access("/dev/shm", W_OK) == 0 ? shm : tmp;
    const char* dir = ::mkdtemp(tmpl);
    if (dir) {
      workdir() = dir;
      std::atexit(removeWorkdir);
    }
    sketchanim::app::studio::StudioOptions o;
    o.workdir = dir ? dir : "/tmp";
    o.executable = "/bin/false";
    o.decodeInChild = false;  // the decoders are fuzzed in-process
    o.maxImageBytes = 1u << 20;
    o.maxProjects = 8;
    o.maxQueued = 8;
    return new Studio(o);  // lives for the whole run
  }();
  return *s;
}

json parsedOrString(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? json(text) : j;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  Studio& s = studio();
  std::vector<std::string> projects, jobs;
  auto pick = [&](std::vector<std::string>& known) {
    if (!known.empty() && in.ConsumeBool()) return known[in.ConsumeIntegralInRange<size_t>(0, known.size() - 1)];
    return in.ConsumeRandomLengthString(48);
  };
  auto keepJob = [&](const json& r) {
    if (r.is_object() && r.contains("job") && r["job"].is_string()) jobs.push_back(r["job"].get<std::string>());
  };
  for (int step = 0; step < 24 && in.remaining_bytes() > 0; ++step) {
    try {
      switch (in.ConsumeIntegralInRange<int>(0, 12)) {
        case 0: projects.push_back(s.createProject()["id"].get<std::string>()); break;
        case 1: (void)s.project(pick(projects)); break;
        case 2: (void)s.putSketch(pick(projects), in.ConsumeRandomLengthString(8192)); break;
        case 3: (void)s.putSkeleton(pick(projects), parsedOrString(in.ConsumeRandomLengthString(4096))); break;
        case 4: (void)s.putSketchSkeleton(pick(projects), parsedOrString(in.ConsumeRandomLengthString(4096))); break;
        case 5: keepJob(s.startMap(pick(projects))); break;
        case 6: keepJob(s.startAnimate(pick(projects), parsedOrString(in.ConsumeRandomLengthString(512)))); break;
        case 7: (void)s.job(pick(jobs)); break;
        case 8: s.cancelJob(pick(jobs)); break;
        case 9: (void)s.resultFile(pick(projects), in.ConsumeRandomLengthString(64)); break;
        case 10: (void)s.frameFile(pick(projects), in.ConsumeIntegral<long>()); break;
        case 11: (void)s.sketchFile(pick(projects)); break;
        case 12: s.deleteProject(pick(projects)); break;
      }
    } catch (const ApiError& e) {
      if (e.status < 400 || e.status > 599) {
        std::fprintf(stderr, "ApiError with status %d: %s\n", e.status, e.what());
        ::abort();
      }
    }
  }
  for (const auto& id : projects) {
    try {
      s.deleteProject(id);
    } catch (const ApiError&) {
    }
  }
  return 0;
}
