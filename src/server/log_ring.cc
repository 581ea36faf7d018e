// CollisionService: its log. The request path formats a line into a fixed ring and never writes
// (stdio locks); the builder thread or FlushLog drains the ring to the sink; other threads write
// at once. Rate limits keep a flood of one kind from flooding the log.

#include "collision_service_internal.h"

#include <cstdarg>
#include <cstdio>

namespace craneguard {

void CollisionService::Log(const char* format, ...) noexcept {
  // The service thread never writes to the sink itself (stdio locks): the line goes into a
  // fixed ring that the builder thread drains. A full ring drops lines and counts them.
  const uint32_t head = log_head_.load(std::memory_order_relaxed);
  if (head - log_tail_.load(std::memory_order_acquire) >= kLogLines) {
    log_dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  va_list args;
  va_start(args, format);
  std::vsnprintf(log_ring_[head % kLogLines].data(), kLogLineSize, format, args);
  va_end(args);
  log_head_.store(head + 1, std::memory_order_release);
}

void CollisionService::LogNow(const char* format, ...) noexcept {
  char line[kLogLineSize];
  va_list args;
  va_start(args, format);
  std::vsnprintf(line, sizeof line, format, args);
  va_end(args);
  std::lock_guard<std::mutex> lock(log_mutex_);
  Emit(line);
}

void CollisionService::Emit(const char* line) noexcept {
  if (log_) log_(log_context_, line);
  else std::fprintf(stderr, "craneguard serve: %s\n", line);
}

void CollisionService::FlushLog() noexcept {
  std::lock_guard<std::mutex> lock(log_mutex_);
  const uint32_t head = log_head_.load(std::memory_order_acquire);
  uint32_t tail = log_tail_.load(std::memory_order_relaxed);
  for (; tail != head; ++tail) Emit(log_ring_[tail % kLogLines].data());
  log_tail_.store(tail, std::memory_order_release);
  const uint64_t dropped = log_dropped_.exchange(0);
  if (dropped > 0) {
    char line[96];
    std::snprintf(line, sizeof line, "%llu log lines dropped (the log could not keep up)", static_cast<unsigned long long>(dropped));
    Emit(line);
  }
}

bool CollisionService::ShouldLog(uint64_t count) const noexcept {
  return count <= static_cast<uint64_t>(config_.log_first) || count % static_cast<uint64_t>(config_.log_every) == 0;
}

}  // namespace craneguard
