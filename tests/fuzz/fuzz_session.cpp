// libFuzzer target: the session reader on arbitrary file bytes (written to a temporary file, as a
// session arrives), then every table read the verbs do: meta, meshes, samples, events, hashes,
// checkpoints (decoded), questionnaire, counts, the embedded scene.
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "fuzz_common.hpp"
#include "record/session_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/staplesim_fuzz_session_" + std::to_string(::getpid()) + ".db";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const record::SessionReader r(path);
    r.session_meta();
    r.fingerprint();
    r.counts();
    r.samples();
    r.rejected_samples();
    r.events();
    r.hashes();
    r.hash_at(r.end_step() - 1);
    int decoded = 0;
    for (const record::CheckpointInfo& c : r.checkpoints()) {
      if (decoded++ >= 4) break;
      r.load_checkpoint(c.step);
    }
    r.questionnaire();
    const std::vector<sim::MeshBlob> blobs = r.mesh_blobs();
    const sim::Scene sc = sim::parse_scene(r.scene_json(), path + ":meta.scene_json", ".", &blobs);
    (void)sc;
  } catch (const sim::InputError&) {
  }
  std::remove(path.c_str());
  return 0;
}
