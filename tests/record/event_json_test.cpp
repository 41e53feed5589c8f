// The record boundary of the typed events: every kind written as JSON and read back into the same
// struct; numbers with the precision they carry; an older row (unrounded numbers, a timing field)
// reads as the event this build makes; bad rows are refused naming the field.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "record/event_json.hpp"
#include "sim/error.hpp"

namespace {

using sim::event_round;

std::vector<sim::Event> one_of_each() {
  std::vector<sim::Event> v;
  v.push_back({1, sim::GraspEvent{"forceps", 12, {{"A", 8}, {"B", 4}}, event_round(0.30000000000000004, sim::kEventJawSteps)}});
  v.push_back({2, sim::ReleaseEvent{"forceps", 12, 0.2}});
  v.push_back({3, sim::InsertEvent{"cartridge", "B", "B", event_round(0.5089999999999956, sim::kEventMmSteps)}});
  v.push_back({4, sim::WithdrawEvent{"anvil", ""}});
  v.push_back({5, sim::LockEvent{{0.001, -2.25, 12.0, 0.0993}}});
  v.push_back({6, sim::UnlockEvent{{0.0, 0.0, 12.0, 0.2}, "stapler opened"}});
  sim::FireEvent f;
  f.angle_deg = 1.5;
  f.depth_anvil_mm = 52;
  f.depth_cartridge_mm = 40.5;
  f.layers_anvil = 9;
  f.layers_cartridge = 7;
  f.layers_cut = 7;
  f.limb_a = "A";
  f.limb_b = "B";
  f.jc_a = 14;
  f.jc_b = 4;
  f.lock_step = 32850;
  f.am_a = 15;
  f.am_b = 5;
  f.dj_a = -0.5;
  f.dj_b = -0.5;
  v.push_back({7, f});
  v.push_back({8, sim::FireRefusedEvent{3.25, 10, 11, 2, 2, "stapler not locked"}});
  sim::SplitEvent s{sim::CutSpec{9, 0, 1, 14, 4, 12}, {}};
  s.stats.links_removed = 54;
  s.stats.links_removed_by_ring = {18, 36};
  s.stats.open_start = {true, false};
  s.stats.splitting_vertices = {29, 28};
  v.push_back({9, s});
  sim::JoinEvent j;
  j.cut = s.cut;
  j.stats.seam_links_added = 18;
  j.stats.max_shift_mm = event_round(1.3159490707581263, sim::kEventMmSteps);
  j.rebuild_bending = true;
  j.rest_length = "current";
  j.end_u = 0.5;
  v.push_back({9, j});
  v.push_back({10, sim::SplitRejectedEvent{"no layer", 3, 1, 2}});
  v.push_back({11, sim::RejectedSampleEvent{"stapler", 12345, "position is not finite", 1}});
  v.push_back({12, sim::InstabilityEvent{"non-finite position", {7, 9}, std::numeric_limits<double>::quiet_NaN()}});
  return v;
}

TEST(EventJson, EveryKindReadsBackIntoTheSameStruct) {
  const std::vector<sim::Event> v = one_of_each();
  ASSERT_EQ(v.size(), std::size(sim::kEventKinds));
  for (size_t i = 0; i < v.size(); ++i) {
    EXPECT_EQ(v[i].kind(), sim::kEventKinds[i]);
    const std::string text = record::event_payload(v[i]);
    const sim::Event back = record::event_from_row(v[i].step, v[i].kind(), text, "t.db");
    EXPECT_EQ(back, v[i]) << v[i].kind() << " " << text;
    EXPECT_EQ(record::event_payload(back), text);
  }
}

TEST(EventJson, NumbersCarryTheirPrecision) {
  const std::vector<sim::Event> v = one_of_each();
  EXPECT_EQ(record::event_payload(v[2]), R"({"depth_mm":0.509,"intended_limb":"B","limb":"B","tool":"cartridge"})");
  EXPECT_EQ(record::event_payload(v[0]), R"({"jaw":0.3,"limbs":{"A":8,"B":4},"particles":12,"tool":"forceps"})");
  EXPECT_NE(record::event_payload(v[9]).find(R"("max_shift_mm":1.316)"), std::string::npos) << record::event_payload(v[9]);
  EXPECT_NE(record::event_payload(v[12]).find(R"("value":null)"), std::string::npos);
  // The split's cut records the layers asked for when more than could be cut; absent otherwise.
  EXPECT_NE(record::event_payload(v[8]).find(R"("layers_requested":12)"), std::string::npos);
  sim::SplitEvent plain = *v[8].as<sim::SplitEvent>();
  plain.cut.layers_requested = -1;
  EXPECT_EQ(record::event_payload({9, plain}).find("layers_requested"), std::string::npos);
}

// A row written before events were typed: float noise and a wall-clock field.
TEST(EventJson, OlderRowsReadAsThisBuildsEvents) {
  const sim::Event ins = record::event_from_row(
      3, "insert", R"({"depth_mm":0.5089999999999956,"intended_limb":"B","limb":"B","tool":"cartridge"})", "old.db");
  EXPECT_EQ(ins, one_of_each()[2]);
  const sim::Event join = record::event_from_row(
      9, "join", R"({"layers_cut":9,"max_shift_mm":1.3159490707581263,"timing_us":58.181,"seam_links_added":18})", "old.db");
  EXPECT_EQ(join.as<sim::JoinEvent>()->stats.max_shift_mm, 1.316);
  EXPECT_EQ(record::event_payload(join).find("timing_us"), std::string::npos);
  // Fields added later (am/dj at the fire) are unknown in older rows.
  const sim::Event fire = record::event_from_row(7, "fire", R"({"layers_cut":5,"limb_a":"A","limb_b":"B"})", "old.db");
  EXPECT_EQ(fire.as<sim::FireEvent>()->am_a, -1);
  EXPECT_EQ(fire.as<sim::FireEvent>()->lock_step, -1);
}

TEST(EventJson, BadRowsNameTheField) {
  auto message = [](const char* kind, const char* payload) {
    try {
      record::event_from_row(42, kind, payload, "bad.db");
    } catch (const sim::InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("teleport", "{}"), "bad.db: events row at step 42 kind: unknown event kind 'teleport'");
  EXPECT_EQ(message("grasp", "[1]"), "bad.db: events row at step 42 payload: not a JSON object");
  EXPECT_EQ(message("grasp", "{\"particles\":\"many\"}"),
            "bad.db: events row at step 42 payload.particles: expected an integer, found \"many\"");
  EXPECT_EQ(message("split", "{\"open_start\":[true]}"),
            "bad.db: events row at step 42 payload.open_start: expected an array of 2, found [true]");
  EXPECT_EQ(message("insert", "{\"depth_mm\":\"deep\"}"),
            "bad.db: events row at step 42 payload.depth_mm: expected a number, found \"deep\"");
}

}  // namespace
