// State hash and serialisation: round trip, sensitivity to one ulp, the topology cache.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "sim/error.hpp"
#include "sim/grid.hpp"
#include "sim/hash.hpp"
#include "sim/serialize.hpp"

namespace {

sim::State grid_state() {
  sim::TriMesh box;
  for (double x : {-0.015, 0.015})
    for (double y : {-0.015, 0.015})
      for (double z : {0.0, 0.12}) box.vertices.push_back({x, y, z});
  sim::LimbSpec sp;
  sp.layers = 8;
  sp.per_layer = 10;
  sp.rings = 2;
  sp.mass = 0.01;
  sp.stretch = {10, 0.01};
  sp.bend = {2, 0.001};
  sp.construction = sim::GridConstruction::Straight;  // a point box: the paper's bounding-box grid
  sim::State s;
  sim::build_limb(sp, box, 0, s);
  sim::SkinnedMesh m;
  m.bindings.push_back({sim::BindKind::Quad, 3, 0.25, 0.5, 1e-4});
  m.bindings.push_back({sim::BindKind::Quad, 4, 0.5, 0.5, 0});
  m.bindings.push_back({sim::BindKind::Quad, 5, 0.75, 0.5, 0});
  m.triangles.push_back({0, 1, 2});
  s.meshes.push_back(m);
  s.tools.push_back({});
  s.tools[0].extra = {1.5, 2.5};
  s.anchors.push_back({7, 0, {0.001, 0, 0}, 20, 0.02});
  return s;
}

}  // namespace

TEST(StateHash, SerialisationRoundTripIsExact) {
  sim::State s = grid_state();
  s.v[3] = {1e-3, -2e-3, 3e-3};
  s.step = 1234;
  const std::string bytes = sim::serialize_state(s);
  const sim::State r = sim::deserialize_state(bytes);
  EXPECT_EQ(sim::serialize_state(r), bytes);
  EXPECT_EQ(sim::state_hash(r), sim::state_hash(s));
  EXPECT_EQ(r.links.size(), s.links.size());
  EXPECT_EQ(r.tools[0].extra, s.tools[0].extra);
}

TEST(StateHash, OneUlpAnywhereChangesTheHash) {
  const sim::State base = grid_state();
  const uint64_t h0 = sim::state_hash(base);
  {
    sim::State s = base;
    s.x[17].y = std::nextafter(s.x[17].y, 1.0);
    EXPECT_NE(sim::state_hash(s), h0);
  }
  {
    sim::State s = base;
    s.v[0].z = std::nextafter(0.0, 1.0);
    EXPECT_NE(sim::state_hash(s), h0);
  }
  {
    sim::State s = base;
    s.tools[0].position.x = std::nextafter(0.0, -1.0);
    EXPECT_NE(sim::state_hash(s), h0);
  }
  {
    sim::State s = base;
    s.warm_dv[5].x = std::nextafter(0.0, 1.0);
    EXPECT_NE(sim::state_hash(s), h0);
  }
  {  // the second warm-start vector (the solver extrapolates from both)
    sim::State s = base;
    ASSERT_EQ(s.warm_dv_prev.size(), s.x.size());
    s.warm_dv_prev[7].z = std::nextafter(0.0, -1.0);
    EXPECT_NE(sim::state_hash(s), h0);
  }
  {  // topology: a link's rest length, bumped version as the rule says
    sim::State s = base;
    s.links[11].rest = std::nextafter(s.links[11].rest, 1.0);
    ++s.topology_version;
    EXPECT_NE(sim::state_hash(s), h0);
  }
  {  // a mesh binding
    sim::State s = base;
    s.meshes[0].bindings[1].u = std::nextafter(0.5, 1.0);
    ++s.topology_version;
    EXPECT_NE(sim::state_hash(s), h0);
  }
  {  // -0.0 and +0.0 are different bits
    sim::State s = base;
    s.v[1].x = -0.0;
    EXPECT_NE(sim::state_hash(s), h0);
  }
}

TEST(StateHash, TopologyCacheFollowsTheVersion) {
  sim::State s = grid_state();
  const uint64_t before = sim::topology_hash(s);
  EXPECT_EQ(before, sim::topology_hash_uncached(s));
  s.links[0].alive = false;
  ++s.topology_version;
  EXPECT_NE(sim::topology_hash(s), before);
  EXPECT_EQ(sim::topology_hash(s), sim::topology_hash_uncached(s));
}

TEST(StateHash, CorruptBlobsAreRefusedWithAReason) {
  const std::string bytes = sim::serialize_state(grid_state());
  EXPECT_THROW(sim::deserialize_state(bytes.substr(0, bytes.size() / 2), "x"), sim::InputError);
  EXPECT_THROW(sim::deserialize_state(bytes + "z", "x"), sim::InputError);
  std::string bad = bytes;
  bad[0] ^= 0x55;
  try {
    sim::deserialize_state(bad, "ckpt@1000");
    FAIL();
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), "ckpt@1000");
    EXPECT_NE(std::string(e.what()).find("magic"), std::string::npos);
  }
}

// Format 3 (before the second warm-start vector) is still read: everything else the same, no
// warm_dv_prev; format 2 is refused with the format named.
TEST(StateHash, Format3StatesAreReadWithoutTheSecondWarmStart) {
  sim::State s = grid_state();
  for (size_t i = 0; i < s.warm_dv.size(); ++i) s.warm_dv[i] = {1e-3 * static_cast<double>(i), -2e-4, 0.5};
  s.warm_dv_prev.clear();
  s.topology_version = 0x1234567890abcdefULL;  // a marker: the (empty) warm_dv_prev count precedes it
  const std::string v4 = sim::serialize_state(s);
  const std::string marker(reinterpret_cast<const char*>(&s.topology_version), 8);
  const size_t at = v4.find(marker);
  ASSERT_NE(at, std::string::npos);
  ASSERT_GE(at, 16u);
  ASSERT_EQ(v4.substr(at - 8, 8), std::string(8, '\0'));  // the count 0 of warm_dv_prev
  std::string v3 = v4.substr(0, at - 8) + v4.substr(at);
  const uint32_t three = 3;
  std::memcpy(&v3[4], &three, 4);
  const sim::State r = sim::deserialize_state(v3, "old.ckpt");
  EXPECT_TRUE(r.warm_dv_prev.empty());
  EXPECT_EQ(sim::serialize_state(r), v4);
  std::string v2 = v3;
  const uint32_t two = 2;
  std::memcpy(&v2[4], &two, 4);
  try {
    sim::deserialize_state(v2, "older.ckpt");
    FAIL();
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), "older.ckpt");
    EXPECT_NE(std::string(e.what()).find("state format 2"), std::string::npos);
  }
}

// The bulk path of the per-step hasher equals feeding the same words one at a time, from any lane
// offset, and the algorithm is pinned (a session file stores these digests: changing them silently
// would make every recorded session diverge).
TEST(StateHash, LaneHasherBulkEqualsWordByWordAndIsPinned) {
  std::vector<uint64_t> w(37);
  for (size_t i = 0; i < w.size(); ++i) w[i] = 0x0123456789ABCDEFull * (i + 1) ^ (i << 40);
  for (size_t lead = 0; lead < 9; ++lead) {
    sim::LaneHasher one, bulk;
    for (size_t i = 0; i < lead; ++i) { one.u64(i); bulk.u64(i); }
    for (uint64_t v : w) one.u64(v);
    bulk.words(w.data(), w.size());
    EXPECT_EQ(bulk.digest(), one.digest()) << "lead " << lead;
  }
  sim::LaneHasher pin;
  for (uint64_t i = 0; i < 100; ++i) pin.u64(i);
  EXPECT_EQ(pin.digest(), 0x7c3e94a68540779bull) << std::hex << pin.digest();
}

// Any single changed word changes the digest, wherever it is (each lane update is a bijection).
TEST(StateHash, LaneHasherEverySingleWordMatters) {
  std::vector<uint64_t> w(64, 0);
  sim::LaneHasher h0;
  h0.words(w.data(), w.size());
  for (size_t i = 0; i < w.size(); ++i)
    for (uint64_t bit : {uint64_t{1}, uint64_t{1} << 63}) {
      std::vector<uint64_t> v = w;
      v[i] ^= bit;
      sim::LaneHasher h;
      h.words(v.data(), v.size());
      EXPECT_NE(h.digest(), h0.digest()) << "word " << i;
    }
}
