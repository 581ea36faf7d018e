#pragma once
/// @file
/// Output files that appear whole or not at all, and never replace an input of the same run.
///
/// Every craneguard writer (PLY, STL, CSV, JSON, OctoMap, run logs) goes through AtomicOutput:
/// the bytes go to a temporary file in the destination's folder, every write, the flush, the
/// fsync and the close are checked, and only then is the temporary renamed over the destination.
/// A failure (a full disk, a write error, an exception in the writer) removes the temporary and
/// leaves whatever was at the destination untouched.

#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "craneguard/common/input_tracking.h"

namespace craneguard {

/// One output file being written. Not thread-safe; not copyable.
class AtomicOutput {
 public:
  /// Creates the temporary file beside `path`.
  /// @throws LoadError naming `path` when it exists but is not a regular file (a device, a FIFO,
  ///         a folder), when it is an input this process read (see TrackInputs), or when the
  ///         temporary cannot be created.
  explicit AtomicOutput(std::string path);
  /// Removes the temporary unless Commit() succeeded.
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  /// The stream to write to (binary: no newline translation).
  std::ostream& stream();
  /// Flushes, syncs and closes the temporary, checking each step, then renames it into place.
  /// @throws LoadError naming the destination and the system's reason (e.g. "No space left on device").
  void Commit();
  const std::string& path() const { return path_; }

 private:
  struct Impl;
  std::string path_;
  std::unique_ptr<Impl> impl_;
};

/// Checks that each of a command's outputs could be written now, as AtomicOutput would (not a
/// folder, a device or an input of this command; a temporary can be created beside it), leaving
/// nothing behind: a command calls it once its inputs are read and before it writes its first
/// output, so one bad output path never leaves another output replaced.
/// @throws LoadError naming the first path that could not be written, or the second name of a
///         file given twice (by any name: a symlink, a hard link).
void CheckOutputsWritable(const std::vector<std::string>& paths);

/// Writes `path` atomically with `write`, which fills the stream (and may throw: then nothing is written).
void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write);
}  // namespace craneguard
