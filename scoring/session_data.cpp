// SessionData: what scoring reads from a session file without re-simulating it.
#include <filesystem>

#include "record/session_reader.hpp"
#include "replay/session_replay.hpp"
#include "scoring/metrics.hpp"
#include "scoring/sha256.hpp"
#include "sim/input.hpp"
#include "sim/model.hpp"

namespace scoring {

namespace {
std::string meta_or(const std::map<std::string, std::string>& m, const std::string& k, const std::string& def = "") {
  const auto it = m.find(k);
  return it == m.end() ? def : it->second;
}
}  // namespace

SessionData read_session(const std::string& path) {
  const record::SessionReader r(path);
  SessionData s;
  const std::map<std::string, std::string> meta = r.meta();
  const record::SessionMeta sm = r.session_meta();
  SessionInfo& in = s.info;
  in.file = std::filesystem::path(path).filename().string();
  in.digest = sha256_file_hex(path);
  in.scene_digest = sha256_hex(sm.scene_json);
  in.study = meta_or(meta, "study");
  in.participant = sm.participant;
  in.cohort = sm.cohort;
  in.experience = meta_or(meta, "experience");
  const std::string syn = meta_or(meta, "synthetic");
  in.synthetic = syn == "1" || syn == "true";
  if (meta.count("attempt")) in.attempt = sm.attempt;
  in.status = r.status();
  const record::BuildFingerprint fp = r.fingerprint();
  in.build = fp.version + " " + fp.compiler + (fp.source_digest.empty() ? "" : " sim:" + fp.source_digest.substr(0, 12));
  s.steps = r.steps_recorded();
  s.dt = sm.dt;
  in.steps = s.steps;
  in.dt_s = s.dt;
  s.events = r.events();

  const std::shared_ptr<const sim::Scene> scene = replay::scene_of(r);
  {
    // The limb layouts (radius, layer spacing) as the simulator builds them: the compiled model, no
    // world (nothing is stepped here).
    const std::shared_ptr<const sim::Model> model = sim::Model::compile(scene);
    for (size_t l = 0; l < scene->limbs.size(); ++l) {
      const sim::LimbLayout& lay = model->limbs()[l];
      s.limbs.push_back({scene->limbs[l].name, lay.layers, lay.per_layer, scene->limbs[l].antimesenteric,
                         lay.radius * 1e3, lay.layer_spacing * 1e3});
    }
  }
  const size_t n = static_cast<size_t>(std::max<int64_t>(s.steps, 0));
  std::map<std::string, size_t> index;
  for (const sim::ToolSpec& t : scene->tools) {
    ToolTrack tr;
    tr.name = t.name;
    tr.kind = t.kind;
    tr.length_mm = t.length * 1e3;
    const sim::Vec3 p0 = t.start_position * 1e3;
    const sim::Vec3 tip0 = p0 + sim::rotate(t.start_orientation, sim::Vec3{tr.length_mm, 0, 0});
    tr.tip_mm.assign(n, tip0);
    tr.q.assign(n, t.start_orientation);
    tr.jaw.assign(n, 1.0);
    index[t.name] = s.tools.size();
    s.tools.push_back(std::move(tr));
  }
  // The applied sample of each step; between them the pose is held.
  std::vector<int64_t> last(s.tools.size(), -1);
  auto fill = [&](size_t t, int64_t upto) {  // hold the pose of step last[t] through step upto - 1
    ToolTrack& tr = s.tools[t];
    for (int64_t k = last[t] + 1; k < upto && k < static_cast<int64_t>(n); ++k)
      if (last[t] >= 0) {
        tr.tip_mm[k] = tr.tip_mm[last[t]];
        tr.q[k] = tr.q[last[t]];
        tr.jaw[k] = tr.jaw[last[t]];
      }
  };
  r.for_each_sample(0, s.steps, [&](const record::SampleRow& row) {
    if (!row.applied) return;
    const auto it = index.find(row.tool);
    if (it == index.end() || row.step < 0 || row.step >= static_cast<int64_t>(n)) return;
    const size_t t = it->second;
    fill(t, row.step);
    const sim::HapticSample hs = sim::dequantize(row.q, row.tool);
    ToolTrack& tr = s.tools[t];
    const sim::Quat q = sim::qnormalized(hs.orientation);
    tr.tip_mm[row.step] = hs.position_mm + sim::rotate(q, sim::Vec3{tr.length_mm, 0, 0});
    tr.q[row.step] = q;
    tr.jaw[row.step] = hs.jaw;
    last[t] = row.step;
  });
  for (size_t t = 0; t < s.tools.size(); ++t) fill(t, static_cast<int64_t>(n));
  return s;
}

}  // namespace scoring
