#include "record/event_json.hpp"

#include <array>
#include <cmath>
#include <map>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>
#include <limits>
#include <nlohmann/json.hpp>

#include "sim/error.hpp"

namespace record {

namespace {

using nlohmann::json;

// One list of fields per kind, walked by the writer and by the reader (so the two cannot disagree).
// A field absent from a payload keeps its default (rows of older builds lack later fields).
template <class IO>
void fields(IO& io, sim::GraspEvent& e) {
  io("tool", e.tool);
  io("particles", e.particles);
  io("limbs", e.limbs);
  io.real("jaw", e.jaw, sim::kEventJawSteps);
}
template <class IO>
void fields(IO& io, sim::ReleaseEvent& e) {
  io("tool", e.tool);
  io("particles", e.particles);
  io.real("jaw", e.jaw, sim::kEventJawSteps);
}
template <class IO>
void fields(IO& io, sim::InsertEvent& e) {
  io("tool", e.tool);
  io("limb", e.limb);
  io("intended_limb", e.intended_limb);
  io.real("depth_mm", e.depth_mm, sim::kEventMmSteps);
}
template <class IO>
void fields(IO& io, sim::WithdrawEvent& e) {
  io("tool", e.tool);
  io("limb", e.limb);
}
template <class IO>
void pose(IO& io, sim::StaplerPose& p) {
  io.real("angle_deg", p.angle_deg, sim::kEventDegSteps);
  io.real("heel_offset_mm", p.heel_offset_mm, sim::kEventMmSteps);
  io.real("lateral_mm", p.lateral_mm, sim::kEventMmSteps);
  io.real("jaw", p.jaw, sim::kEventJawSteps);
}
template <class IO>
void fields(IO& io, sim::LockEvent& e) {
  pose(io, e.pose);
}
template <class IO>
void fields(IO& io, sim::UnlockEvent& e) {
  pose(io, e.pose);
  io("reason", e.reason);
}
template <class IO>
void fields(IO& io, sim::FireRefusedEvent& e) {
  io.real("angle_deg", e.angle_deg, sim::kEventDegSteps);
  io.real("depth_anvil_mm", e.depth_anvil_mm, sim::kEventMmSteps);
  io.real("depth_cartridge_mm", e.depth_cartridge_mm, sim::kEventMmSteps);
  io("layers_anvil", e.layers_anvil);
  io("layers_cartridge", e.layers_cartridge);
  io("reason", e.reason);
}
template <class IO>
void fields(IO& io, sim::FireEvent& e) {
  io.real("angle_deg", e.angle_deg, sim::kEventDegSteps);
  io.real("depth_anvil_mm", e.depth_anvil_mm, sim::kEventMmSteps);
  io.real("depth_cartridge_mm", e.depth_cartridge_mm, sim::kEventMmSteps);
  io("layers_anvil", e.layers_anvil);
  io("layers_cartridge", e.layers_cartridge);
  io("layers_cut", e.layers_cut);
  io("limb_a", e.limb_a);
  io("limb_b", e.limb_b);
  io("jc_a", e.jc_a);
  io("jc_b", e.jc_b);
  io.real("heel_offset_mm", e.heel_offset_mm, sim::kEventMmSteps);
  io.real("lateral_mm", e.lateral_mm, sim::kEventMmSteps);
  io.real("jaw", e.jaw, sim::kEventJawSteps);
  io("lock_step", e.lock_step);
  io("am_a", e.am_a);
  io("am_b", e.am_b);
  io.real("dj_a", e.dj_a, sim::kEventLinkSteps);
  io.real("dj_b", e.dj_b, sim::kEventLinkSteps);
}
template <class IO>
void cut(IO& io, sim::CutSpec& c) {
  io("layers_cut", c.layers_cut);
  io("limb_a", c.limb_a);
  io("limb_b", c.limb_b);
  io("jc_a", c.jc_a);
  io("jc_b", c.jc_b);
  io.optional("layers_requested", c.layers_requested, int64_t{-1});  // only when >= 0
}
template <class IO>
void fields(IO& io, sim::SplitEvent& e) {
  cut(io, e.cut);
  sim::SplitStats& a = e.stats;
  io("links_removed", a.links_removed);
  io("links_removed_by_ring", a.links_removed_by_ring);
  io("quads_removed", a.quads_removed);
  io("quads_partially_split", a.quads_partially_split);
  io("splitting_vertices", a.splitting_vertices);
  io("vertices_duplicated", a.vertices_duplicated);
  io("triangles_below", a.triangles_below);
  io("label_fallbacks", a.label_fallbacks);
  io("open_start", a.open_start);
  io("reached_end", a.reached_end);
}
template <class IO>
void fields(IO& io, sim::JoinEvent& e) {
  cut(io, e.cut);
  sim::JoinStats& b = e.stats;
  io("links_added", b.links_added);
  io("seam_links_added", b.seam_links_added);
  io("bending_links_added", b.bending_links_added);
  io("quads_added", b.quads_added);
  io("cubes_added", b.cubes_added);
  io("shear_links_removed", b.shear_links_removed);
  io("shear_links_added", b.shear_links_added);
  io("hinges_removed", b.hinges_removed);
  io("hinges_added", b.hinges_added);
  io("vertices_remapped", b.vertices_remapped);
  io("vertices_refit", b.vertices_refit);
  io("vertices_clamped", b.vertices_clamped);
  io("vertices_inserted", b.vertices_inserted);
  io("triangles_added", b.triangles_added);
  io("seam_points_merged", b.seam_points_merged);
  io.real("max_shift_mm", b.max_shift_mm, sim::kEventMmSteps);
  io.real("max_vertex_shift_mm", b.max_vertex_shift_mm, sim::kEventMmSteps);
  io("rebuild_bending", e.rebuild_bending);
  io("conforming_seam", e.conforming_seam);
  io("rest_length", e.rest_length);
  io.real("end_u", e.end_u, sim::kEventLinkSteps);
  io("seam_at_cut", e.seam_at_cut);
  io("seam", e.seam);
}
template <class IO>
void fields(IO& io, sim::SplitRejectedEvent& e) {
  io("reason", e.reason);
  io("layers_cut", e.layers_cut);
  io("jc_a", e.jc_a);
  io("jc_b", e.jc_b);
}
template <class IO>
void fields(IO& io, sim::RejectedSampleEvent& e) {
  io("tool", e.tool);
  io("device_time_us", e.device_time_us);
  io("reason", e.reason);
  io("index", e.index);
}
template <class IO>
void fields(IO& io, sim::InstabilityEvent& e) {
  io("reason", e.reason);
  io("particles", e.particles);
  io.real("value", e.value, sim::kEventValueSteps);  // non-finite: null
  io.optional("remedy", e.remedy, std::string());      // only when there is one
}

struct Writer {
  json j = json::object();
  template <class T>
  void operator()(const char* key, const T& v) {
    j[key] = v;
  }
  void real(const char* key, double v, double) { j[key] = v; }  // rounded when made; NaN/inf -> null
  void optional(const char* key, const std::string& v, const std::string& absent) {
    if (v != absent) j[key] = v;
  }
  void optional(const char* key, int64_t v, int64_t absent) {
    if (v != absent) j[key] = v;
  }
};

struct Reader {
  const json& j;
  const std::string& file;
  const std::string& where;

  [[noreturn]] void bad(const char* key, const std::string& what) const {
    throw sim::InputError(file, where + " payload." + key, what);
  }
  const json* get(const char* key) const {
    const auto it = j.find(key);
    return it == j.end() ? nullptr : &*it;
  }
  template <class I>
  void integer(const char* key, const json& x, I& v) const {
    if (!x.is_number_integer()) bad(key, "expected an integer, found " + x.dump());
    if (x.is_number_unsigned() ? x.get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<I>::max())
                               : (x.get<int64_t>() < static_cast<int64_t>(std::numeric_limits<I>::min()) ||
                                  x.get<int64_t>() > static_cast<int64_t>(std::numeric_limits<I>::max())))
      bad(key, "integer " + x.dump() + " out of range");
    v = static_cast<I>(x.is_number_unsigned() ? static_cast<int64_t>(x.get<uint64_t>()) : x.get<int64_t>());
  }
  void operator()(const char* key, int64_t& v) const {
    if (const json* x = get(key)) integer(key, *x, v);
  }
  void operator()(const char* key, int& v) const {
    if (const json* x = get(key)) integer(key, *x, v);
  }
  void operator()(const char* key, bool& v) const {
    if (const json* x = get(key)) {
      if (!x->is_boolean()) bad(key, "expected true or false, found " + x->dump());
      v = x->get<bool>();
    }
  }
  void operator()(const char* key, std::string& v) const {
    if (const json* x = get(key)) {
      if (!x->is_string()) bad(key, "expected a string, found " + x->dump());
      v = x->get<std::string>();
    }
  }
  template <class I, size_t N>
  void operator()(const char* key, std::array<I, N>& v) const {
    if (const json* x = get(key)) {
      if (!x->is_array() || x->size() != N) bad(key, "expected an array of " + std::to_string(N) + ", found " + x->dump());
      for (size_t i = 0; i < N; ++i) element(key, (*x)[i], v[i]);
    }
  }
  template <class I>
  void operator()(const char* key, std::vector<I>& v) const {
    if (const json* x = get(key)) {
      if (!x->is_array() || x->size() > 4096) bad(key, "expected an array (at most 4096 entries), found " + x->dump());
      v.assign(x->size(), I{});
      for (size_t i = 0; i < x->size(); ++i) element(key, (*x)[i], v[i]);
    }
  }
  void operator()(const char* key, std::map<std::string, int64_t>& v) const {
    if (const json* x = get(key)) {
      if (!x->is_object()) bad(key, "expected an object, found " + x->dump());
      v.clear();
      for (auto it = x->begin(); it != x->end(); ++it) integer(key, it.value(), v[it.key()]);
    }
  }
  template <class I>
  void element(const char* key, const json& x, I& v) const {
    if constexpr (std::is_same_v<I, bool>) {
      if (!x.is_boolean()) bad(key, "expected true or false, found " + x.dump());
      v = x.get<bool>();
    } else {
      integer(key, x, v);
    }
  }
  void real(const char* key, double& v, double steps) const {
    const json* x = get(key);
    if (!x) return;
    if (x->is_null()) v = std::numeric_limits<double>::quiet_NaN();  // a non-finite value
    else if (x->is_number()) v = sim::event_round(x->get<double>(), steps);
    else bad(key, "expected a number, found " + x->dump());
  }
  void optional(const char* key, int64_t& v, int64_t) const { (*this)(key, v); }
  void optional(const char* key, std::string& v, const std::string&) const { (*this)(key, v); }
};

}  // namespace

std::string event_payload(const sim::Event& e) {
  Writer w;
  std::visit([&](const auto& d) { fields(w, const_cast<std::decay_t<decltype(d)>&>(d)); }, e.data);
  return w.j.dump(-1, ' ', false, json::error_handler_t::replace);
}

sim::Event event_from_row(int64_t step, std::string_view kind, const std::string& payload, const std::string& file) {
  const std::string where = "events row at step " + std::to_string(step);
  size_t index = std::size(sim::kEventKinds);
  for (size_t i = 0; i < std::size(sim::kEventKinds); ++i)
    if (sim::kEventKinds[i] == kind) index = i;
  if (index == std::size(sim::kEventKinds))
    throw sim::InputError(file, where + " kind", "unknown event kind '" + std::string(kind) + "'");
  const json j = json::parse(payload, nullptr, false);
  if (!j.is_object()) throw sim::InputError(file, where + " payload", "not a JSON object");
  sim::Event e;
  e.step = step;
  // The variant alternative at `index`, default-constructed, then its fields read.
  [&]<size_t... I>(std::index_sequence<I...>) {
    ((I == index ? (void)(e.data.emplace<I>()) : (void)0), ...);
  }(std::make_index_sequence<std::variant_size_v<sim::EventData>>{});
  Reader r{j, file, where};
  std::visit([&](auto& d) { fields(r, d); }, e.data);
  return e;
}

}  // namespace record
