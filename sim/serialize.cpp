#include "sim/serialize.hpp"

#include <bit>
#include <cstring>
#include <type_traits>
#include <vector>

#include "sim/error.hpp"
#include "sim/hash.hpp"

namespace sim {

namespace {

constexpr uint32_t kMagic = 0x53545354;  // "TSTS"
// 2: particle arrays one after another (x, v, inv_mass, mass); 3: hinges, shear links; 4: the
// solver's second warm-start vector (warm_dv_prev; format 3 is still read, without it).
constexpr uint32_t kFormat = 4;

static_assert(sizeof(Vec3) == 3 * sizeof(double) && std::is_trivially_copyable_v<Vec3>,
              "particle arrays are written and hashed as contiguous doubles");

// Field-by-field, little-endian on every supported target (x86-64, aarch64): memcpy of scalars.
class Out {
 public:
  std::string s;
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_arithmetic_v<T>);
    const size_t n = s.size();
    s.resize(n + sizeof(T));
    std::memcpy(&s[n], &v, sizeof(T));
  }
  void vec(const Vec3& v) { pod(v.x); pod(v.y); pod(v.z); }
  void quat(const Quat& q) { pod(q.w); pod(q.x); pod(q.y); pod(q.z); }
  void count(size_t n) { pod(static_cast<uint64_t>(n)); }
  // Length, then the elements' doubles in order (Vec3: x, y, z).
  template <class T>
  void array(const std::vector<T>& a) {
    count(a.size());
    const size_t n = s.size(), bytes = a.size() * sizeof(T);
    s.resize(n + bytes);
    if (bytes) std::memcpy(&s[n], a.data(), bytes);
  }
};

class In {
 public:
  In(const std::string& s, const std::string& what) : s_(s), what_(what) {}
  template <class T>
  T pod() {
    T v;
    if (pos_ + sizeof(T) > s_.size()) throw InputError(what_, "state", "truncated at byte " + std::to_string(pos_));
    std::memcpy(&v, s_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  Vec3 vec() { Vec3 v; v.x = pod<double>(); v.y = pod<double>(); v.z = pod<double>(); return v; }
  Quat quat() { Quat q; q.w = pod<double>(); q.x = pod<double>(); q.y = pod<double>(); q.z = pod<double>(); return q; }
  size_t count(size_t elem_bytes) {
    const uint64_t n = pod<uint64_t>();
    if (elem_bytes && n > (s_.size() - pos_) / elem_bytes)
      throw InputError(what_, "state", "array length " + std::to_string(n) + " exceeds the data");
    return static_cast<size_t>(n);
  }
  // What Out::array wrote (the length is checked against the bytes left).
  template <class T>
  void array(std::vector<T>& a) {
    const size_t n = count(sizeof(T));
    a.resize(n);
    if (n) std::memcpy(static_cast<void*>(a.data()), s_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  bool done() const { return pos_ == s_.size(); }

 private:
  const std::string& s_;
  std::string what_;
  size_t pos_ = 0;
};

// The one description of the canonical state: serialisation and hashing both walk it, so they can
// never disagree on what "the state" is. Topology (links, quads, cubes, meshes) is walked
// separately because it changes rarely: its digest is cached per topology_version.
template <class W>
void walk_topology(W& w, const State& s) {
  w.count(s.links.size());
  for (const Link& l : s.links) {
    w.pod(l.a); w.pod(l.b); w.pod(l.rest); w.pod(l.stiffness); w.pod(l.damping); w.pod(l.ring);
    w.pod(static_cast<uint8_t>(l.kind)); w.pod(static_cast<uint8_t>(l.alive));
  }
  w.count(s.quads.size());
  for (const Quad& q : s.quads) {
    for (uint32_t p : q.p) w.pod(p);
    w.pod(q.limb); w.pod(q.flags);
  }
  w.count(s.cubes.size());
  for (const Cube& c : s.cubes)
    for (uint32_t p : c.p) w.pod(p);
  w.count(s.hinges.size());
  for (const Hinge& h : s.hinges) {
    for (uint32_t p : h.p) w.pod(p);
    w.pod(h.quad[0]); w.pod(h.quad[1]); w.pod(h.rest); w.pod(h.stiffness); w.pod(h.damping);
    w.pod(static_cast<uint8_t>(h.alive));
  }
  w.count(s.meshes.size());
  for (const SkinnedMesh& m : s.meshes) {
    w.count(m.bindings.size());
    for (const Binding& b : m.bindings) {
      w.pod(static_cast<uint8_t>(b.kind)); w.pod(b.element); w.pod(b.u); w.pod(b.v); w.pod(b.h);
    }
    w.count(m.triangles.size());
    for (const Tri& t : m.triangles) { w.pod(t[0]); w.pod(t[1]); w.pod(t[2]); }
  }
}

template <class W>
void walk_dynamic(W& w, const State& s) {
  // Particle arrays whole (bulk copies and bulk hashing: this part is hashed every step).
  w.pod(s.step);
  w.array(s.x);
  w.array(s.v);
  w.array(s.inv_mass);
  w.array(s.mass);
  w.count(s.anchors.size());
  for (const AnchorSpring& a : s.anchors) {
    w.pod(a.particle); w.pod(a.tool); w.vec(a.local); w.pod(a.stiffness); w.pod(a.damping);
  }
  w.count(s.tools.size());
  for (const ToolState& t : s.tools) {
    w.vec(t.position); w.quat(t.orientation); w.vec(t.velocity); w.pod(t.jaw); w.pod(t.buttons);
    w.pod(t.last_sample_time_us); w.vec(t.force); w.pod(t.flags);
    w.count(t.extra.size());
    for (double d : t.extra) w.pod(d);
  }
  w.array(s.warm_dv);
  w.array(s.warm_dv_prev);
  w.pod(s.topology_version);
}

template <class W>
void walk(W& w, const State& s) {
  walk_dynamic(w, s);
  walk_topology(w, s);
}

// Hashes what walk() writes, without building the bytes.
class HashW {
 public:
  LaneHasher h;
  template <class T>
  void pod(const T& v) {
    if constexpr (std::is_floating_point_v<T>) h.f64(v);
    else h.u64(static_cast<uint64_t>(v));
  }
  void vec(const Vec3& v) { h.f64(v.x); h.f64(v.y); h.f64(v.z); }
  void quat(const Quat& q) { h.f64(q.w); h.f64(q.x); h.f64(q.y); h.f64(q.z); }
  void count(size_t n) { h.u64(n); }
  template <class T>
  void array(const std::vector<T>& a) {
    h.u64(a.size());
    h.words(a.data(), a.size() * (sizeof(T) / 8));
  }
};

}  // namespace

std::string serialize_state(const State& s) {
  Out o;
  size_t bytes = 128 + s.x.size() * 112 + s.links.size() * 36 + s.quads.size() * 19 + s.cubes.size() * 32 + s.hinges.size() * 57 +
                 s.tools.size() * 200 + s.anchors.size() * 46;  // a bound, so the string grows once
  for (const SkinnedMesh& m : s.meshes) bytes += 16 + m.bindings.size() * 29 + m.triangles.size() * 12;
  o.s.reserve(bytes);
  o.pod(kMagic);
  o.pod(kFormat);
  walk(o, s);
  return std::move(o.s);
}

State deserialize_state(const std::string& bytes, const std::string& what) {
  In in(bytes, what);
  if (in.pod<uint32_t>() != kMagic) throw InputError(what, "state", "not a staplesim state (bad magic)");
  const uint32_t fmt = in.pod<uint32_t>();
  if (fmt != kFormat && fmt != 3) throw InputError(what, "state", "state format " + std::to_string(fmt) + " is not supported");
  State s;
  // dynamic part
  s.step = in.pod<int64_t>();
  in.array(s.x);
  const size_t np = s.x.size();
  in.array(s.v);
  in.array(s.inv_mass);
  in.array(s.mass);
  if (s.v.size() != np || s.inv_mass.size() != np || s.mass.size() != np)
    throw InputError(what, "state", "particle arrays of different lengths");
  auto check_particle = [&](uint32_t p, const char* field) {
    if (p >= np) throw InputError(what, field, "particle index " + std::to_string(p) + " out of range");
  };
  s.anchors.resize(in.count(46));
  for (AnchorSpring& a : s.anchors) {
    a.particle = in.pod<uint32_t>(); a.tool = in.pod<uint16_t>(); a.local = in.vec();
    a.stiffness = in.pod<double>(); a.damping = in.pod<double>();
    check_particle(a.particle, "anchors");
  }
  s.tools.resize(in.count(8));
  for (ToolState& t : s.tools) {
    t.position = in.vec(); t.orientation = in.quat(); t.velocity = in.vec(); t.jaw = in.pod<double>();
    t.buttons = in.pod<uint32_t>(); t.last_sample_time_us = in.pod<int64_t>(); t.force = in.vec();
    t.flags = in.pod<uint32_t>();
    t.extra.resize(in.count(8));
    for (double& d : t.extra) d = in.pod<double>();
  }
  for (const AnchorSpring& a : s.anchors)
    if (a.tool >= s.tools.size()) throw InputError(what, "anchors", "tool index out of range");
  in.array(s.warm_dv);
  if (fmt >= 4) in.array(s.warm_dv_prev);  // format 3 has none: the first step starts from warm_dv
  s.topology_version = in.pod<uint64_t>();
  // topology
  s.links.resize(in.count(36));
  for (Link& l : s.links) {
    l.a = in.pod<uint32_t>(); l.b = in.pod<uint32_t>(); l.rest = in.pod<double>(); l.stiffness = in.pod<double>();
    l.damping = in.pod<double>(); l.ring = in.pod<uint16_t>(); l.kind = static_cast<LinkKind>(in.pod<uint8_t>());
    l.alive = in.pod<uint8_t>() != 0;
    if (static_cast<uint8_t>(l.kind) > static_cast<uint8_t>(LinkKind::Shear))
      throw InputError(what, "links", "unknown link kind " + std::to_string(static_cast<int>(l.kind)));
    check_particle(l.a, "links"); check_particle(l.b, "links");
  }
  s.quads.resize(in.count(19));
  for (Quad& q : s.quads) {
    for (uint32_t& p : q.p) { p = in.pod<uint32_t>(); check_particle(p, "quads"); }
    q.limb = in.pod<uint16_t>(); q.flags = in.pod<uint8_t>();
  }
  s.cubes.resize(in.count(32));
  for (Cube& c : s.cubes)
    for (uint32_t& p : c.p) { p = in.pod<uint32_t>(); check_particle(p, "cubes"); }
  s.hinges.resize(in.count(57));
  for (Hinge& h : s.hinges) {
    for (uint32_t& p : h.p) { p = in.pod<uint32_t>(); check_particle(p, "hinges"); }
    h.quad[0] = in.pod<uint32_t>(); h.quad[1] = in.pod<uint32_t>();
    if (h.quad[0] >= s.quads.size() || h.quad[1] >= s.quads.size())
      throw InputError(what, "hinges", "quad index out of range");
    h.rest = in.pod<double>(); h.stiffness = in.pod<double>(); h.damping = in.pod<double>();
    h.alive = in.pod<uint8_t>() != 0;
  }
  s.meshes.resize(in.count(8));
  for (SkinnedMesh& m : s.meshes) {
    m.bindings.resize(in.count(29));
    for (Binding& b : m.bindings) {
      b.kind = static_cast<BindKind>(in.pod<uint8_t>()); b.element = in.pod<uint32_t>();
      b.u = in.pod<double>(); b.v = in.pod<double>(); b.h = in.pod<double>();
    }
    m.triangles.resize(in.count(12));
    for (Tri& t : m.triangles)
      for (uint32_t& k : t) {
        k = in.pod<uint32_t>();
        if (k >= m.bindings.size()) throw InputError(what, "triangles", "vertex index out of range");
      }
  }
  for (const SkinnedMesh& m : s.meshes)
    for (const Binding& b : m.bindings) {
      const size_t lim = b.kind == BindKind::Quad ? s.quads.size() : s.cubes.size();
      if (b.element >= lim) throw InputError(what, "bindings", "element index out of range");
    }
  if (!in.done()) throw InputError(what, "state", "trailing bytes after the state");
  return s;
}

uint64_t topology_hash(const State& s) {
  if (s.topology_hash_cache.version != s.topology_version || !s.topology_hash_cache.valid) {
    HashW w;
    walk_topology(w, s);
    s.topology_hash_cache = {true, s.topology_version, w.h.digest()};
  }
  return s.topology_hash_cache.hash;
}

uint64_t topology_hash_uncached(const State& s) {
  HashW w;
  walk_topology(w, s);
  return w.h.digest();
}

uint64_t state_hash(const State& s) {
  HashW w;
  walk_dynamic(w, s);
  w.h.u64(topology_hash(s));
  return w.h.digest();
}

uint64_t layout_hash() {
  // The serialised format only: tag, version, byte order and the sizes of the structs whose fields
  // it writes (a field added without a version bump shows here). Nothing about the platform: the
  // architecture, compiler and CPU are fingerprint notes (record/fingerprint.hpp), so a recording
  // from another architecture with the same format is replayed, and verified, without --force.
  Hasher h;
  h.u64(kMagic);
  h.u64(kFormat);
  h.u64(std::endian::native == std::endian::little ? 1 : 2);
  h.u64(sizeof(Link)); h.u64(sizeof(Quad)); h.u64(sizeof(Binding)); h.u64(sizeof(ToolState));
  return h.digest();
}

}  // namespace sim
