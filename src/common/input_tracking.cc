#include "craneguard/common/input_tracking.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <atomic>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace craneguard {
namespace {

// A file's identity: its device and inode, and when the inode was created where the file system
// says (an inode freed and given to a new file gets a new birth time, so a recycled inode is not
// taken for an input; links and metadata changes leave it alone, unlike the change time).
struct FileId {
  dev_t dev = 0;
  ino_t ino = 0;
  bool has_birth = false;
  struct statx_timestamp birth {};
  std::string path;
};

// The identity of what `path` names (or of `fd` itself, with an empty path); false when it cannot be looked up.
bool Identify(int fd, const char* path, FileId* id) {
  struct statx stx {};
  const int flags = *path ? 0 : AT_EMPTY_PATH;
  if (::statx(fd, path, flags, STATX_INO | STATX_BTIME, &stx) != 0) return false;
  id->dev = makedev(stx.stx_dev_major, stx.stx_dev_minor);
  id->ino = stx.stx_ino;
  id->has_birth = (stx.stx_mask & STATX_BTIME) != 0;
  id->birth = stx.stx_btime;
  return true;
}

std::atomic<bool> g_tracking{false};
std::mutex g_inputs_mutex;
std::vector<FileId> g_inputs;  // bounded below: a command reads a few hundred files at most
constexpr std::size_t kMaxTrackedInputs = 1 << 16;

// The input the file named `path` is, or nullptr.
const FileId* FindInput(const std::string& path) {
  FileId file;
  if (!Identify(AT_FDCWD, path.c_str(), &file)) return nullptr;
  for (const auto& id : g_inputs) {
    if (id.dev != file.dev || id.ino != file.ino) continue;
    if (id.has_birth && file.has_birth && (id.birth.tv_sec != file.birth.tv_sec || id.birth.tv_nsec != file.birth.tv_nsec)) continue;
    return &id;
  }
  return nullptr;
}

}  // namespace

void TrackInputs(bool enabled) {
  std::lock_guard<std::mutex> lock(g_inputs_mutex);
  g_tracking = enabled;
  if (!enabled) g_inputs.clear();
}

std::vector<std::string> TrackedInputs() {
  std::lock_guard<std::mutex> lock(g_inputs_mutex);
  std::vector<std::string> paths;
  for (const FileId& id : g_inputs) paths.push_back(id.path);
  return paths;
}

namespace internal {

bool FindTrackedInput(const std::string& path, std::string* input) {
  if (!g_tracking) return false;
  std::lock_guard<std::mutex> lock(g_inputs_mutex);
  const FileId* in = FindInput(path);
  if (in == nullptr) return false;
  *input = in->path;
  return true;
}

void RecordInput(const std::string& path, int fd) {
  if (!g_tracking) return;
  FileId id;
  if (!Identify(fd, "", &id)) return;
  id.path = path;
  std::lock_guard<std::mutex> lock(g_inputs_mutex);
  for (const FileId& known : g_inputs)
    if (known.dev == id.dev && known.ino == id.ino && known.has_birth == id.has_birth && known.birth.tv_sec == id.birth.tv_sec &&
        known.birth.tv_nsec == id.birth.tv_nsec)
      return;
  // A process that reads more files than this forgets the oldest (a command reads a few hundred).
  if (g_inputs.size() >= kMaxTrackedInputs) g_inputs.erase(g_inputs.begin());
  g_inputs.push_back(std::move(id));
}

}  // namespace internal
}  // namespace craneguard
