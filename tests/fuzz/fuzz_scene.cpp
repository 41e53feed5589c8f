// libFuzzer target: the scene loader (sim::parse_scene) on arbitrary JSON text. Mesh files are
// looked up in an empty set of embedded blobs (as for a session's scene), so no file is read.
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<sim::MeshBlob> none;
  try {
    const sim::Scene sc = sim::parse_scene(fuzz::bytes(data, size), "fuzz-scene.json", "/nonexistent", &none);
    (void)sc;
  } catch (const sim::InputError&) {
  }
  return 0;
}
