// Timing: task time, phase times from the events, idle time.
#include <algorithm>

#include "scoring/metrics.hpp"

namespace scoring {

namespace {


int first_of_kind(const SessionData& s, sim::ToolKind k) {
  for (size_t t = 0; t < s.tools.size(); ++t)
    if (s.tools[t].kind == k) return static_cast<int>(t);
  return -1;
}

}  // namespace

Timeline timing_metrics(const SessionData& s, const std::vector<Kinematics>& kin, const ScoringConfig& cfg,
                        std::vector<Metric>& out) {
  Timeline tl;
  const double dt = s.dt;
  for (const Kinematics& k : kin)
    if (k.first_motion >= 0 && (tl.start < 0 || k.first_motion < tl.start)) tl.start = k.first_motion;
  for (const sim::Event& e : s.events)
    if (const auto* f = e.as<sim::FireEvent>(); f && tl.fire < 0) {
      tl.fire = e.step;
      if (f->lock_step >= 0) tl.lock = f->lock_step;
    }
  if (tl.fire >= 0 && tl.lock < 0)  // an older session: the last lock before the fire
    for (const sim::Event& e : s.events)
      if (e.kind() == "lock" && e.step <= tl.fire) tl.lock = e.step;
  for (const sim::Event& e : s.events)
    if (e.kind() == "withdraw" && (tl.fire < 0 || e.step >= tl.fire)) tl.end = e.step;
  if (tl.end < 0 && tl.start >= 0) {  // never withdrawn: the last motion
    for (const Kinematics& k : kin)
      for (int64_t i = static_cast<int64_t>(k.speed_mm_s.size()) - 1; i > tl.end; --i)
        if (k.speed_mm_s[i] > cfg.idle_speed_mm_s) {
          tl.end = i;
          break;
        }
  }
  const bool task = tl.start >= 0 && tl.end > tl.start;
  add_metric(out, "task_time", "timing", "", task ? std::optional<double>((tl.end - tl.start) * dt) : std::nullopt, "s",
             task ? std::optional<int64_t>(tl.end) : std::nullopt, true,
             "first tool motion (a tool tip motion_start_mm from its start) to the last withdrawal of a fork");

  auto phase = [&](const std::string& id, const std::string& name, const std::string& tool, int64_t a, int64_t b,
                   bool lower, const std::string& def) {
    const bool ok = a >= 0 && b >= a;
    add_metric(out, id, "timing", tool, ok ? std::optional<double>((b - a) * dt) : std::nullopt, "s",
               ok ? std::optional<int64_t>(b) : std::nullopt, lower, def);
    if (ok) tl.phases.push_back({name, a, b});
  };
  // Grasp -> release of the first grasp.
  int64_t g = -1, rel = -1;
  std::string gtool;
  for (const sim::Event& e : s.events) {
    if (e.kind() == "grasp" && g < 0) {
      g = e.step;
      gtool = tool_of(e);
    } else if (e.kind() == "release" && g >= 0 && rel < 0 && tool_of(e) == gtool) {
      rel = e.step;
    }
  }
  phase("grasp_to_release", gtool.empty() ? "grasp" : gtool + " holds the rim", gtool, g, rel, true,
        "first grasp to the release by the same forceps");
  // Each fork: first motion -> first insertion.
  int64_t last_insert_before_lock = -1;
  for (sim::ToolKind kind : {sim::ToolKind::StaplerAnvil, sim::ToolKind::StaplerCartridge}) {
    const int t = first_of_kind(s, kind);
    if (t < 0) continue;
    int64_t ins = -1;
    for (const sim::Event& e : s.events)
      if (e.kind() == "insert" && tool_of(e) == s.tools[t].name) {
        if (ins < 0) ins = e.step;
        if (tl.lock < 0 || e.step <= tl.lock) last_insert_before_lock = std::max(last_insert_before_lock, e.step);
      }
    phase("approach_to_insert", s.tools[t].name + " approach", s.tools[t].name, kin[t].first_motion, ins, true,
          "the fork's first motion to its first insertion into a limb");
  }
  phase("insert_to_lock", "closing", "", tl.lock >= 0 ? last_insert_before_lock : -1, tl.lock, true,
        "the later insertion of the two forks to the lock the fire used");
  add_metric(out, "compression_time", "timing", "",
             tl.fire >= 0 && tl.lock >= 0 ? std::optional<double>((tl.fire - tl.lock) * dt) : std::nullopt, "s",
             tl.fire >= 0 ? std::optional<int64_t>(tl.fire) : std::nullopt, false,
             "lock to fire: the time the closed stapler compressed the tissue before firing");
  if (tl.fire >= 0 && tl.lock >= 0) tl.phases.push_back({"compression", tl.lock, tl.fire});
  int64_t unlock = -1;
  for (const sim::Event& e : s.events)
    if (e.kind() == "unlock" && tl.fire >= 0 && e.step > tl.fire && unlock < 0) unlock = e.step;
  phase("fire_to_unlock", "opening", "", tl.fire, unlock, true, "fire to the first unlock after it");
  phase("unlock_to_withdraw", "withdrawal", "", unlock, unlock >= 0 ? tl.end : -1, true,
        "unlock after the fire to the last withdrawal of a fork");

  // Idle: every tool tip slower than idle_speed_mm_s for at least idle_min_s, within the task and
  // outside the compression (lock -> fire), where stillness is the task.
  double idle = 0;
  int64_t periods = 0;
  if (task) {
    int64_t a = -1;
    for (int64_t k = tl.start; k <= tl.end + 1; ++k) {
      bool still = k <= tl.end && !(tl.lock >= 0 && tl.fire >= 0 && k >= tl.lock && k <= tl.fire);
      for (size_t t = 0; still && t < kin.size(); ++t) still = kin[t].speed_mm_s[k] < cfg.idle_speed_mm_s;
      if (still && a < 0) a = k;
      if (!still && a >= 0) {
        const double d = (k - a) * dt;
        if (d >= cfg.idle_min_s) {
          idle += d;
          ++periods;
        }
        a = -1;
      }
    }
  }
  add_metric(out, "idle_time", "timing", "", task ? std::optional<double>(idle) : std::nullopt, "s",
             task ? std::optional<int64_t>(tl.end) : std::nullopt, true,
             "total time, within the task and outside the compression, every tool tip was slower than "
             "idle_speed_mm_s for at least idle_min_s");
  add_metric(out, "idle_periods", "timing", "", task ? std::optional<double>(periods) : std::nullopt, "count",
             task ? std::optional<int64_t>(tl.end) : std::nullopt, true, "number of idle periods counted in idle_time");
  std::sort(tl.phases.begin(), tl.phases.end(),
            [](const Phase& x, const Phase& y) { return x.from_step != y.from_step ? x.from_step < y.from_step : x.name < y.name; });
  return tl;
}

// The tool an event names (grasp, release, insert, withdraw), else empty.
std::string tool_of(const sim::Event& e) {
  if (const auto* x = e.as<sim::GraspEvent>()) return x->tool;
  if (const auto* x = e.as<sim::ReleaseEvent>()) return x->tool;
  if (const auto* x = e.as<sim::InsertEvent>()) return x->tool;
  if (const auto* x = e.as<sim::WithdrawEvent>()) return x->tool;
  return std::string();
}

}  // namespace scoring
