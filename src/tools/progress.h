#pragma once
// A progress line for long commands (sweeps, validation, benchmarks, scans): done/total, the
// rate and the time left, redrawn in place on stderr. Only when stderr is a terminal and the
// command is not printing --json, so logs, pipes and machine-read output stay clean.

#include <chrono>
#include <cstddef>
#include <string>

namespace craneguard::tools {

/// "label: 37/200 (18%), 3.2/s, 51 s left" — what the line shows after `elapsed_s` seconds.
std::string FormatProgress(const std::string& label, std::size_t done, std::size_t total, double elapsed_s);

class Progress {
 public:
  /// Shows nothing when `quiet` (e.g. --json) or when stderr is not a terminal.
  Progress(std::string label, std::size_t total, bool quiet = false);
  /// As above, with `terminal` standing in for "stderr is a terminal" (tests). Nothing is drawn
  /// before `delay_s` seconds have passed, so short work leaves the terminal alone.
  Progress(std::string label, std::size_t total, bool quiet, bool terminal, double delay_s = 0.5);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// `done` items of `total` are finished. Redraws at most five times a second.
  void Update(std::size_t done);
  /// As Update(done), when the total is known only as the work goes.
  void Update(std::size_t done, std::size_t total);
  /// Clears the line (the destructor does it too).
  void Finish();
  bool enabled() const { return enabled_; }

 private:
  std::string label_;
  std::size_t total_;
  bool enabled_;
  bool shown_ = false;
  double delay_s_;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace craneguard::tools
