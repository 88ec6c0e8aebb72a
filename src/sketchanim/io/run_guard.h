// What one run of a command owns and must protect, process-wide:
//  - its inputs: no output of the run may replace one (or, for a folder
//    output, a folder holding one), whatever the path's spelling (trailing
//    slashes, "." and "..", symlinks, hard links: device and inode);
//  - its temporaries: created exclusively by the run (never a name that
//    already existed), removed if the run is interrupted;
//  - its child processes (ffmpeg): stopped if the run is interrupted.
// The CLI's interrupt handler calls abandonRun() on SIGINT/SIGTERM/SIGHUP.
// A long-lived process (the studio) registers no inputs; its temporaries and
// children are still tracked while they live.
#pragma once
#include <sys/types.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace sketchanim {

/// The path as the file system resolves it: absolute, trailing slashes and
/// "."/".." removed, symlinks of its existing part followed.
std::filesystem::path normalizedPath(const std::string& path);

/// True when a and b name the same file: the same normalized path, or both
/// exist and have the same device and inode (hard links, bind mounts).
bool samePath(const std::string& a, const std::string& b);

/// True when path lies inside folder (after normalization), or is it.
bool pathInside(const std::string& path, const std::string& folder);

/// Registers files the run reads (empty names are ignored). From then on
/// refuseInputOverwrite() refuses them as outputs.
void protectInputs(const std::vector<std::string>& inputs);
/// Forgets every protected input (tests; a new run in the same process).
void clearProtectedInputs();

/// Throws InputError("<out>: output would overwrite the input ...") when out
/// is a protected input or, with asFolder (an output that replaces a whole
/// folder), when a protected input lies inside it.
void refuseInputOverwrite(const std::string& out, bool asFolder);

/// Throws InputError("<out>: is a device/FIFO/socket ...") when out exists
/// and is neither a regular file nor a folder: outputs are written under a
/// temporary name and renamed into place, which would replace the node.
void refuseSpecialFile(const std::string& out);

/// Creates the temporary for finalPath: "<dir>/.<stem>.tmp-<pid>-<n><ext>",
/// an empty file (or, asFolder, an empty folder) that did not exist before
/// (O_EXCL / mkdir; a taken name is skipped, never reused), registered so an
/// interrupted run removes it. Throws InputError when it cannot be created.
std::string createTemporary(const std::string& finalPath, bool asFolder);
/// Renames the temporary onto finalPath (replacing a folder there when
/// asFolder) and forgets it, atomically with respect to abandonRun().
/// Throws InputError when the rename fails (the temporary stays registered).
void commitTemporary(const std::string& temp, const std::string& finalPath, bool asFolder);
/// Removes the temporary (file or folder) and forgets it.
void discardTemporary(const std::string& temp);

/// Runs spawn (which starts a child process and returns its pid, or -1) and
/// registers the child, atomically with respect to abandonRun().
pid_t spawnRegisteredChild(const std::function<pid_t()>& spawn);
/// Forgets a child once it has been reaped.
void unregisterChild(pid_t pid);

/// For an interrupted run, just before it exits: kills and reaps every
/// registered child, removes every registered temporary, and keeps the
/// registry locked, so no thread of the run creates another before the
/// process ends. Never returns the lock.
void abandonRun();

}  // namespace sketchanim
