// libFuzzer target for the URDF loader (src/model/urdf_loader.cc over expat, urdfdom and tinyxml2). The
// input is the URDF text; meshes it names are resolved relative to the work folder the test
// gives (CRANEGUARD_FUZZ_WORKDIR), so the bundled crane's meshes load too. A LoadError is the
// right answer to a bad file; a crash, a sanitizer report, any other exception, or a model that
// loads with a non-finite or beyond-limit length (which float clouds would turn into inf) is a finding.
// urdfdom's XML parser (TinyXML) is not instrumented, so ASan cannot see it read past the text:
// whatever the XML check lets through is parsed by it again from the end of a page followed by
// an inaccessible one, where such a read faults.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <sys/mman.h>
#include <tinyxml.h>
#include <unistd.h>

#include "craneguard/common/error.h"
#include "model/urdf_parse.h"
#include "model/urdf_xml_check.h"

namespace {
std::string g_path = "fuzz.urdf";

void ParseWithTinyXmlAtTheEndOfAPage(const std::string& xml) {
  const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  const std::size_t body = (xml.size() + 1 + page - 1) / page * page;
  void* map = mmap(nullptr, body + page, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (map == MAP_FAILED) std::abort();
  char* const base = static_cast<char*>(map);
  if (mprotect(base + body, page, PROT_NONE) != 0) std::abort();
  char* const text = base + body - (xml.size() + 1);
  std::memcpy(text, xml.data(), xml.size());
  text[xml.size()] = '\0';
  {
    TiXmlDocument doc;
    doc.Parse(text);
  }
  munmap(map, body + page);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("CRANEGUARD_FUZZ_WORKDIR")) g_path = std::string(dir) + "/fuzz.urdf";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  try {
    craneguard::internal::CheckUrdfXml(xml, g_path);
    ParseWithTinyXmlAtTheEndOfAPage(xml);
  } catch (const craneguard::LoadError&) {
  }
  craneguard::UrdfLoadOptions options;
  options.use_ros_package_path = false;
  // Geometry on every other input: the loader's checks of meshes and primitives get fuzzed
  // without every input paying for mesh loading.
  options.load_geometry = size % 2 == 0;
  try {
    const craneguard::RobotModel model = craneguard::internal::ParseUrdf(xml, g_path, options);
    constexpr double kLimit = craneguard::kMaxModelLength_m;
    for (const craneguard::Joint& j : model.joints())
      if (!j.X_PJ.matrix().allFinite() || !(j.X_PJ.translation().norm() <= kLimit)) {
        std::fprintf(stderr, "urdf_fuzzer: joint '%s' has an origin beyond the model limit\n", j.name.c_str());
        std::abort();
      }
    for (const craneguard::Link& l : model.links())
      if (l.collision_mesh.vertices.cols() > 0 &&
          (!l.collision_mesh.vertices.allFinite() || !(l.collision_mesh.vertices.colwise().norm().maxCoeff() <= 3 * kLimit))) {
        std::fprintf(stderr, "urdf_fuzzer: link '%s' has geometry beyond the model limit\n", l.name.c_str());
        std::abort();
      }
  } catch (const craneguard::LoadError&) {
  }
  return 0;
}
