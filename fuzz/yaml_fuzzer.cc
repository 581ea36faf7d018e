// libFuzzer target for the YAML loaders: an input with a top-level "server:" key goes to
// ServerConfig::Load (which loads the scenario it names), one with "family:" to SceneFamily::Load
// (which loads its base scenario and scene), any other to Scenario::Load. The loaders
// take a path (the file's folder anchors the model, scene and scenario it names), so each input is
// written to a file in the work folder the test gives (CRANEGUARD_FUZZ_WORKDIR), beside links to
// the project's models, scenarios and configs. A LoadError is the right answer; anything else
// (a crash, a sanitizer report, another exception type) is a finding.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "craneguard/common/error.h"
#include "craneguard/server/server_config.h"
#include "craneguard/sim/scenario.h"
#include "craneguard/sim/scene_family.h"

namespace {
std::string g_path;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("CRANEGUARD_FUZZ_WORKDIR");
  g_path = std::string(dir ? dir : ".") + "/fuzz/input.yaml";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(g_path.c_str(), "wb");
  if (!f) {
    std::fprintf(stderr, "yaml_fuzzer: cannot write %s (is CRANEGUARD_FUZZ_WORKDIR set?)\n", g_path.c_str());
    std::abort();
  }
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto top_level = [&](const char* key) { return text.rfind(key, 0) == 0 || text.find(std::string("\n") + key) != std::string::npos; };
  try {
    if (top_level("server:"))
      (void)craneguard::ServerConfig::Load(g_path);
    else if (top_level("family:"))
      (void)craneguard::SceneFamily::Load(g_path);
    else
      (void)craneguard::Scenario::Load(g_path);
  } catch (const craneguard::LoadError&) {
  }
  return 0;
}
