// Replays fuzz inputs through a fuzz target's LLVMFuzzerTestOneInput without libFuzzer, so the
// sanitized (gcc ASan + UBSan) build runs each target's seeds and corpus against a library that is
// instrumented throughout. Arguments are files or folders (every regular file in a folder, in
// name order); a path that does not exist is reported and skipped (e.g. without
// the third-party test files, or before a fuzzing run has grown a corpus). A finding aborts the process
// (the target's own checks, or the sanitizers'); the input being replayed is printed first.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size);
extern "C" __attribute__((weak)) int LLVMFuzzerInitialize(int* argc, char*** argv);

namespace {

bool Replay(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "fuzz replay: cannot read %s\n", file.c_str());
    return false;
  }
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::fprintf(stderr, "fuzz replay: %s (%zu bytes)\n", file.c_str(), bytes.size());
  // A copy of exactly the input's size, as libFuzzer passes it: a read past the end is caught.
  std::vector<uint8_t> data(bytes.begin(), bytes.end());
  LLVMFuzzerTestOneInput(data.empty() ? nullptr : data.data(), data.size());
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
  std::size_t replayed = 0;
  bool ok = true;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path path(argv[i]);
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
      std::vector<std::filesystem::path> files;
      for (const auto& entry : std::filesystem::directory_iterator(path, ec))
        if (entry.is_regular_file()) files.push_back(entry.path());
      std::sort(files.begin(), files.end());
      std::fprintf(stderr, "fuzz replay: %s: %zu files\n", path.c_str(), files.size());
      for (const auto& f : files) {
        ok = Replay(f) && ok;
        ++replayed;
      }
    } else if (std::filesystem::is_regular_file(path, ec)) {
      ok = Replay(path) && ok;
      ++replayed;
    } else {
      std::fprintf(stderr, "fuzz replay: %s: absent, skipped\n", path.c_str());
    }
  }
  std::printf("fuzz replay: %zu inputs replayed%s\n", replayed, ok ? "" : ", some unreadable");
  return ok ? 0 : 1;
}
