// libFuzzer target: the mesh loader (size and header limits, then assimp's OBJ/STL/PLY readers,
// welding). The first byte picks the format.
#include "fuzz_common.hpp"
#include "sim/mesh_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const char* kExt[3] = {"obj", "stl", "ply"};
  const std::string name = std::string("fuzz-mesh.") + kExt[data[0] % 3];
  try {
    const sim::TriMesh m = sim::load_mesh_from_memory(fuzz::bytes(data + 1, size - 1), name, 1e-3);
    (void)m;
  } catch (const sim::InputError&) {
  }
  return 0;
}
