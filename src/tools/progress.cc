#include "progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <utility>

namespace craneguard::tools {
namespace {

std::string Duration(double s) {
  char buf[32];
  if (!std::isfinite(s)) return "?";
  if (s < 60) std::snprintf(buf, sizeof buf, "%.0f s", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%d min %02d s", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  else std::snprintf(buf, sizeof buf, "%d h %02d min", static_cast<int>(s) / 3600, static_cast<int>(s) / 60 % 60);
  return buf;
}

}  // namespace

std::string FormatProgress(const std::string& label, std::size_t done, std::size_t total, double elapsed_s) {
  char buf[160];
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  const double percent = total > 0 ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 0.0;
  std::string line = label + ": ";
  std::snprintf(buf, sizeof buf, "%zu/%zu (%.0f%%)", done, total, percent);
  line += buf;
  if (done > 0 && elapsed_s > 0) {
    std::snprintf(buf, sizeof buf, rate >= 10 ? ", %.0f/s" : ", %.2g/s", rate);
    line += buf;
    line += ", " + Duration(static_cast<double>(total > done ? total - done : 0) / rate) + " left";
  }
  return line;
}

Progress::Progress(std::string label, std::size_t total, bool quiet)
    : Progress(std::move(label), total, quiet, isatty(STDERR_FILENO) == 1) {}

Progress::Progress(std::string label, std::size_t total, bool quiet, bool terminal, double delay_s)
    : label_(std::move(label)), total_(total), enabled_(terminal && !quiet), delay_s_(delay_s), start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() { Finish(); }

void Progress::Update(std::size_t done) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (!shown_ && std::chrono::duration<double>(now - start_).count() < delay_s_) return;
  if (shown_ && done < total_ && now - last_draw_ < std::chrono::milliseconds(200)) return;
  last_draw_ = now;
  shown_ = true;
  const std::string line = FormatProgress(label_, done, total_, std::chrono::duration<double>(now - start_).count());
  std::fprintf(stderr, "\r\033[K%s", line.c_str());  // carriage return + erase: redraw in place
  std::fflush(stderr);
}

void Progress::Update(std::size_t done, std::size_t total) {
  total_ = total;
  Update(done);
}

void Progress::Finish() {
  if (!shown_) return;
  std::fprintf(stderr, "\r\033[K");
  std::fflush(stderr);
  shown_ = false;
}

}  // namespace craneguard::tools
