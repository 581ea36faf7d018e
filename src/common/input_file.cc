#include "common/input_file.h"

#include <filesystem>
#include <system_error>

#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"

namespace craneguard::internal {

std::uintmax_t CheckInputFile(const std::string& path, std::uintmax_t max_bytes, const char* kind) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw LoadError(path, std::string("cannot look it up (expected ") + kind + "): " + ec.message());
  if (!std::filesystem::exists(status)) throw LoadError(path, std::string("no such file (expected ") + kind + ")");
  if (std::filesystem::is_directory(status)) throw LoadError(path, std::string("is a folder, expected ") + kind);
  if (!std::filesystem::is_regular_file(status)) throw LoadError(path, std::string("not a regular file, expected ") + kind);
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw LoadError(path, "cannot read its size: " + ec.message());
  if (size > max_bytes)
    throw LoadError(path, "is " + std::to_string(size) + " bytes, more than the " + std::to_string(max_bytes) + " " + kind +
                              " may have");
  RecordInput(path);
  return size;
}

bool PathExists(const std::string& path) noexcept {
  std::error_code ec;
  return std::filesystem::exists(path, ec) && !ec;
}

bool IsFolder(const std::string& path) noexcept {
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) && !ec;
}

}  // namespace craneguard::internal
