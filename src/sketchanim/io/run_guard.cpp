#include "sketchanim/io/run_guard.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <mutex>
#include <set>

#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"

namespace sketchanim {
namespace fs = std::filesystem;

namespace {

struct Registry {
  std::mutex mutex;
  std::vector<std::string> inputs;  // as given, compared through samePath
  std::set<std::string> temporaries;
  std::set<pid_t> children;
  unsigned long counter = 0;
};

Registry& registry() {
  static Registry* r = new Registry;  // never destroyed: abandonRun may hold it at exit
  return *r;
}

bool statPath(const std::string& p, struct stat& st) { return ::stat(p.c_str(), &st) == 0; }

const char* specialKind(mode_t mode) {
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "a socket";
  return nullptr;
}

}  // namespace

fs::path normalizedPath(const std::string& path) {
  std::error_code ec;
  fs::path p(withoutTrailingSlash(path));
  fs::path abs = fs::absolute(p, ec);
  if (ec) abs = p;
  fs::path canon = fs::weakly_canonical(abs, ec);
  // "a/t.png/." normalizes to "a/t.png/": the trailing separator goes too.
  return fs::path(withoutTrailingSlash((ec ? abs : canon).lexically_normal().string()));
}

bool samePath(const std::string& a, const std::string& b) {
  if (normalizedPath(a) == normalizedPath(b)) return true;
  struct stat sa{}, sb{};
  return statPath(withoutTrailingSlash(a), sa) && statPath(withoutTrailingSlash(b), sb) &&
         sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

bool pathInside(const std::string& path, const std::string& folder) {
  const fs::path f = normalizedPath(folder);
  // Walk up from path; each ancestor is compared by name and by inode.
  for (fs::path p = normalizedPath(path); !p.empty(); p = p.parent_path()) {
    if (p == f || samePath(p.string(), f.string())) return true;
    if (p == p.parent_path()) break;
  }
  return false;
}

void protectInputs(const std::vector<std::string>& inputs) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const auto& in : inputs)
    if (!in.empty()) r.inputs.push_back(in);
}

void clearProtectedInputs() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.inputs.clear();
}

void refuseInputOverwrite(const std::string& out, bool asFolder) {
  std::vector<std::string> inputs;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    inputs = r.inputs;
  }
  for (const auto& in : inputs) {
    if (samePath(out, in))
      throw inputError(out, "output would overwrite the input " + in + "; choose another name");
    if (asFolder && pathInside(in, out))
      throw inputError(out, "output folder would replace the folder holding the input " + in +
                                "; choose another folder");
  }
}

void refuseSpecialFile(const std::string& out) {
  struct stat st{};
  if (!statPath(withoutTrailingSlash(out), st)) return;
  if (const char* kind = specialKind(st.st_mode))
    throw inputError(out, std::string("is ") + kind +
                              ", not a file or folder; outputs are written to a temporary and renamed into "
                              "place, which would replace it (give a file name)");
}

std::string createTemporary(const std::string& finalPath, bool asFolder) {
  const fs::path p(withoutTrailingSlash(finalPath));
  const std::string stem = p.stem().string(), ext = p.extension().string();
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const std::string name = "." + stem + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(r.counter++) + ext;
    const std::string temp = (p.parent_path() / name).string();
    int rc;
    if (asFolder) {
      rc = ::mkdir(temp.c_str(), 0755);
    } else {
      rc = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0644);
      if (rc >= 0) rc = ::close(rc);
    }
    if (rc == 0) {
      r.temporaries.insert(temp);
      return temp;
    }
    if (errno != EEXIST)
      throw inputError(finalPath, std::string("cannot create a temporary beside it: ") + std::strerror(errno));
  }
  throw inputError(finalPath, "cannot find a free temporary name beside it");
}

void commitTemporary(const std::string& temp, const std::string& finalPath, bool asFolder) {
  const std::string final = withoutTrailingSlash(finalPath);
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::error_code ec;
  if (asFolder && fs::is_directory(final, ec) && !fs::is_symlink(final, ec)) fs::remove_all(final, ec);
  fs::rename(temp, final, ec);
  if (ec) throw inputError(final, "cannot rename the finished output into place: " + ec.message());
  r.temporaries.erase(temp);
}

void discardTemporary(const std::string& temp) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::error_code ec;
  fs::remove_all(temp, ec);
  r.temporaries.erase(temp);
}

pid_t spawnRegisteredChild(const std::function<pid_t()>& spawn) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  pid_t pid = spawn();
  if (pid > 0) r.children.insert(pid);
  return pid;
}

void unregisterChild(pid_t pid) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.children.erase(pid);
}

void abandonRun() {
  Registry& r = registry();
  r.mutex.lock();  // kept: nothing new is created before the process exits
  // Children first: ffmpeg would otherwise finish its file after we remove it.
  for (pid_t pid : r.children) ::kill(pid, SIGKILL);
  for (pid_t pid : r.children) {
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
  }
  r.children.clear();
  std::error_code ec;
  for (const auto& temp : r.temporaries) fs::remove_all(temp, ec);
  r.temporaries.clear();
}

}  // namespace sketchanim
