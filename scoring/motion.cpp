// Motion per tool (at the tool tip) and handling counts.
#include <algorithm>
#include <cmath>

#include "scoring/metrics.hpp"

namespace scoring {

namespace {


double path_mm(const ToolTrack& t, int64_t a, int64_t b) {
  double L = 0;
  for (int64_t k = std::max<int64_t>(a, 0) + 1; k <= b; ++k) L += sim::norm(t.tip_mm[k] - t.tip_mm[k - 1]);
  return L;
}

}  // namespace

void motion_metrics(const SessionData& s, const std::vector<Kinematics>& kin, const Timeline& tl,
                    const ScoringConfig& cfg, std::vector<Metric>& out) {
  const bool task = tl.start >= 0 && tl.end > tl.start;
  const double dt = s.dt;
  for (size_t t = 0; t < s.tools.size(); ++t) {
    const ToolTrack& tr = s.tools[t];
    const Kinematics& k = kin[t];
    const std::string& name = tr.name;
    std::optional<double> path, ang, peak, mean, nmov, smooth, economy;
    std::optional<int64_t> at = task ? std::optional<int64_t>(tl.end) : std::nullopt;
    int64_t peak_step = -1;
    if (task) {
      // Path and rotation from the session start (before the first motion the tip moved less than
      // motion_start_mm) to the end of the task.
      path = path_mm(tr, 0, tl.end);
      double a = 0, vmax = 0, vsum = 0;
      for (int64_t i = 1; i <= tl.end; ++i) {
        const double c = std::min(1.0, std::fabs(tr.q[i].w * tr.q[i - 1].w + tr.q[i].x * tr.q[i - 1].x +
                                                  tr.q[i].y * tr.q[i - 1].y + tr.q[i].z * tr.q[i - 1].z));
        a += 2 * std::acos(c) * 180 / M_PI;
      }
      for (int64_t i = tl.start; i <= tl.end; ++i) {
        vsum += k.speed_mm_s[i];
        if (k.speed_mm_s[i] > vmax) {
          vmax = k.speed_mm_s[i];
          peak_step = i;
        }
      }
      ang = a;
      peak = vmax;
      mean = vsum / static_cast<double>(tl.end - tl.start + 1);
      const auto mv = movements(k.speed_mm_s, dt, cfg.movement_speed_mm_s, cfg.movement_min_s, 0, tl.end);
      nmov = static_cast<double>(mv.size());
      double sum = 0;
      int n = 0;
      for (const auto& [m0, m1] : mv) {
        const double v = ldlj(k.pos_mm, dt, m0, m1);
        if (std::isfinite(v)) {
          sum += v;
          ++n;
        }
      }
      if (n > 0) smooth = sum / n;
    }
    // Economy of the approach: the tool's first motion to its first grasp (forceps) or insertion (fork).
    int64_t goal = -1;
    for (const sim::Event& e : s.events)
      if ((e.kind() == "grasp" || e.kind() == "insert") && tool_of(e) == name) {
        goal = e.step;
        break;
      }
    if (k.first_motion >= 0 && goal > k.first_motion) {  // from the session start: the tool was still before
      const double straight = sim::norm(tr.tip_mm[goal] - tr.tip_mm[0]);
      if (straight > 0) economy = path_mm(tr, 0, goal) / straight;
    }
    add_metric(out, "path_length", "motion", name, path, "mm", at, true,
               "length of the tool-tip polyline from the session start to the end of the task (raw samples, one pose per step)");
    add_metric(out, "angular_path", "motion", name, ang, "deg", at, true,
               "sum of the rotation angles 2 acos|q_k . q_k-1| between consecutive orientations to the end of the task");
    add_metric(out, "economy_of_motion", "motion", name, economy, "ratio",
               economy ? std::optional<int64_t>(goal) : std::nullopt, true,
               "approach phase (session start to the first grasp or insertion): tip path over the straight distance (1 = straight)");
    add_metric(out, "peak_speed", "motion", name, peak, "mm/s", peak_step >= 0 ? std::optional<int64_t>(peak_step) : std::nullopt,
               true, "largest low-passed tip speed over the task");
    add_metric(out, "mean_speed", "motion", name, mean, "mm/s", at, true, "mean low-passed tip speed over the task");
    add_metric(out, "movements", "motion", name, nmov, "count", at, true,
               "velocity-peak segmentation: intervals of low-passed speed above movement_speed_mm_s lasting at least movement_min_s");
    add_metric(out, "smoothness_ldlj", "motion", name, smooth, "1", at, false,
               "mean over the movements of LDLJ = -ln(T^3 / v_peak^2 * integral |d2v/dt2|^2 dt) of the low-passed tip "
               "(Hogan & Sternad 2009; Balasubramanian et al. 2015); higher is smoother");
  }
}

void handling_metrics(const SessionData& s, std::vector<Metric>& out) {
  int64_t grasps = 0, fires = 0, refused = 0, unlocks_before = 0, fire_step = -1;
  for (const sim::Event& e : s.events)
    if (e.kind() == "fire" && fire_step < 0) fire_step = e.step;
  std::map<std::string, int64_t> inserts;
  for (const sim::Event& e : s.events) {
    if (e.kind() == "grasp") ++grasps;
    else if (e.kind() == "fire") ++fires;
    else if (e.kind() == "fire-refused") ++refused;
    else if (e.kind() == "unlock" && (fire_step < 0 || e.step < fire_step)) ++unlocks_before;
    else if (e.kind() == "insert" && (fire_step < 0 || e.step < fire_step)) ++inserts[tool_of(e)];
  }
  int64_t reinsert = 0;
  const std::optional<int64_t> none;
  add_metric(out, "grasps", "handling", "", static_cast<double>(grasps), "count", none, true, "grasp events");
  add_metric(out, "regrasps", "handling", "", static_cast<double>(std::max<int64_t>(0, grasps - 1)), "count", none, true,
             "grasps after the first");
  for (const ToolTrack& t : s.tools) {
    if (t.kind == sim::ToolKind::Forceps) continue;
    const int64_t n = inserts.count(t.name) ? inserts.at(t.name) : 0;
    reinsert += std::max<int64_t>(0, n - 1);
    add_metric(out, "insertions", "handling", t.name, static_cast<double>(n), "count", none, true,
               "insertions of the fork into a limb before the fire");
  }
  add_metric(out, "reinsertions", "handling", "", static_cast<double>(reinsert), "count", none, true,
             "insertions of a fork beyond its first, before the fire");
  add_metric(out, "fire_attempts", "handling", "", static_cast<double>(fires + refused), "count", none, true,
             "presses of the fire button that fired or were refused");
  add_metric(out, "refused_fires", "handling", "", static_cast<double>(refused), "count", none, true,
             "fire-refused events (stapler not locked, a fork not inserted ...)");
  add_metric(out, "unlocks_before_fire", "handling", "", static_cast<double>(unlocks_before), "count", none, true,
             "unlock events before the fire (the stapler opened or lost alignment while closing)");
}

void add_metric(std::vector<Metric>& out, const std::string& id, const std::string& group, const std::string& tool,
                std::optional<double> value, const std::string& unit, std::optional<int64_t> step, bool lower_is_better,
                const std::string& definition, const std::string& limb) {
  Metric m;
  m.id = id;
  m.group = group;
  m.tool = tool;
  if (value && std::isfinite(*value)) m.value = value;
  m.unit = unit;
  m.step = step;
  m.lower_is_better = lower_is_better;
  m.definition = definition;
  m.limb = limb;
  out.push_back(std::move(m));
}

const Metric* find_metric(const std::vector<Metric>& m, const std::string& id, const std::string& tool) {
  for (const Metric& x : m)
    if (x.id == id && x.tool == tool) return &x;
  return nullptr;
}

}  // namespace scoring
