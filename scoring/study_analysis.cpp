#include "scoring/study_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "scoring/stats_holm.hpp"

namespace scoring {
namespace {

int cohort_rank(const std::string& c) {
  if (c == "novice") return 0;
  if (c == "intermediate") return 1;
  if (c == "expert") return 2;
  return 3;
}

bool session_less(const SessionScore& a, const SessionScore& b) {
  const int ra = cohort_rank(a.cohort), rb = cohort_rank(b.cohort);
  if (ra != rb) return ra < rb;
  if (a.cohort != b.cohort) return a.cohort < b.cohort;
  if (a.participant != b.participant) return a.participant < b.participant;
  const int64_t xa = a.attempt.value_or(-1), xb = b.attempt.value_or(-1);
  if (xa != xb) return xa < xb;
  if (a.digest != b.digest) return a.digest < b.digest;
  return a.source < b.source;
}

std::optional<double> value_of(const SessionScore& s, const std::string& id) {
  if (id == kLeakIndexId) return s.leak_index;
  for (const StudyMetric& m : s.metrics)
    if (m.id == id) return m.value;
  return std::nullopt;
}

bool better(double a, double b, bool lower_is_better) { return lower_is_better ? a < b : a > b; }

}  // namespace

int StudyResult::cohort_index(const std::string& c) const {
  for (size_t i = 0; i < cohorts.size(); ++i)
    if (cohorts[i] == c) return static_cast<int>(i);
  return -1;
}

StudyResult analyse_study(std::vector<SessionScore> sessions, const StudyOptions& o) {
  StudyResult r;
  r.cusum = o.cusum;
  std::stable_sort(sessions.begin(), sessions.end(), session_less);

  // The study's scene.
  r.scene_digest = o.scene_digest;
  if (r.scene_digest.empty()) {
    std::map<std::string, int> count;
    for (const SessionScore& s : sessions)
      if (s.status == "completed" && !s.scene_digest.empty()) ++count[s.scene_digest];
    int best = 0;
    for (const auto& [d, n] : count)
      if (n > best) { best = n; r.scene_digest = d; }
  }
  // Inclusion.
  std::map<std::string, std::string> seen;  // digest -> source
  for (SessionScore& s : sessions) {
    std::string why;
    if (s.status != "completed") why = "failed session (status " + (s.status.empty() ? std::string("unknown") : s.status) + ")";
    else if (s.cohort.empty()) why = "no cohort";
    else if (!r.scene_digest.empty() && s.scene_digest != r.scene_digest)
      why = "another scene (" + (s.scene_digest.empty() ? std::string("unknown") : s.scene_digest) + ")";
    else if (seen.count(s.digest)) why = "duplicate of " + seen[s.digest];
    if (!why.empty()) {
      r.excluded.push_back({std::move(s), why});
      continue;
    }
    seen[s.digest] = s.file.empty() ? s.digest : s.file;
    r.included.push_back(std::move(s));
  }
  std::set<std::string> studies;
  for (const SessionScore& s : r.included) {
    if (r.cohort_index(s.cohort) < 0) r.cohorts.push_back(s.cohort);
    studies.insert(s.study);
  }
  r.studies.assign(studies.begin(), studies.end());
  const size_t nc = r.cohorts.size();

  // Metrics: order of first appearance, the leak-risk index last.
  // A headline id names the session-level metric of that id, else every per-tool metric of it.
  std::set<std::string> headline;
  for (const SessionScore& s : r.included)
    for (const std::string& h : s.headline) {
      bool session_level = false;
      for (const StudyMetric& m : s.metrics) session_level = session_level || (m.base_id == h && m.tool.empty());
      for (const StudyMetric& m : s.metrics)
        if (m.base_id == h && (m.tool.empty() || !session_level)) headline.insert(m.id);
    }
  std::vector<MetricInfo> infos;
  std::set<std::string> known;
  for (const SessionScore& s : r.included)
    for (const StudyMetric& m : s.metrics)
      if (known.insert(m.id).second)
        infos.push_back({m.id, m.group, m.unit, m.definition, m.lower_is_better, headline.count(m.id) > 0});
  bool any_leak = false;
  for (const SessionScore& s : r.included) any_leak = any_leak || s.leak_index.has_value();
  if (any_leak)
    infos.push_back({kLeakIndexId, "leak_risk", "points", "leak-risk index 0..100 (scoring configuration)", true, true});

  for (const MetricInfo& info : infos) {
    MetricStudy ms;
    ms.info = info;
    ms.values.assign(nc, {});
    ms.missing.assign(nc, 0);
    for (const SessionScore& s : r.included) {
      const auto v = value_of(s, info.id);
      const size_t c = static_cast<size_t>(r.cohort_index(s.cohort));
      if (v && std::isfinite(*v)) ms.values[c].push_back(*v);
      else ++ms.missing[c];
    }
    for (const auto& v : ms.values) ms.summary.push_back(stats::summarize(v));
    for (size_t a = 0; a < nc; ++a)
      for (size_t b = a + 1; b < nc; ++b) {
        if (ms.values[a].empty() || ms.values[b].empty()) continue;
        PairTest pt;
        pt.a = static_cast<int>(a);
        pt.b = static_cast<int>(b);
        pt.mw = stats::mann_whitney(ms.values[a], ms.values[b]);
        ms.pairs.push_back(pt);
      }
    int nonempty = 0;
    for (const auto& v : ms.values) nonempty += v.empty() ? 0 : 1;
    if (nc >= 3 && nonempty >= 2) ms.kw = stats::kruskal_wallis(ms.values);
    r.metrics.push_back(std::move(ms));
  }
  // Holm across metrics: the Kruskal-Wallis family and one family per pair of cohorts.
  {
    std::vector<double> ps;
    for (const MetricStudy& m : r.metrics) ps.push_back(m.kw ? m.kw->p : std::nan(""));
    const auto adj = stats::holm(ps);
    for (size_t i = 0; i < r.metrics.size(); ++i) r.metrics[i].kw_p_holm = adj[i];
    for (size_t a = 0; a < nc; ++a)
      for (size_t b = a + 1; b < nc; ++b) {
        std::vector<PairTest*> fam;
        std::vector<double> pp;
        for (MetricStudy& m : r.metrics)
          for (PairTest& pt : m.pairs)
            if (pt.a == static_cast<int>(a) && pt.b == static_cast<int>(b)) { fam.push_back(&pt); pp.push_back(pt.mw.p); }
        const auto ad = stats::holm(pp);
        for (size_t i = 0; i < fam.size(); ++i) fam[i]->p_holm = ad[i];
      }
  }

  // Face validity: one answer set per participant (their earliest session that has one).
  {
    std::map<std::string, std::pair<int, std::map<std::string, std::optional<int>>>> by_participant;
    std::string instrument, version;
    std::set<std::string> other;
    for (const SessionScore& s : r.included) {
      if (s.answers.empty()) continue;
      if (instrument.empty()) { instrument = s.q_instrument; version = s.q_version; }
      if (s.q_instrument != instrument || s.q_version != version) {
        other.insert(s.q_instrument + " v" + s.q_version);
        continue;
      }
      const std::string key = s.cohort + "\x1f" + s.participant;
      if (by_participant.count(key)) continue;  // sessions are sorted by attempt: the earliest wins
      auto& entry = by_participant[key];
      entry.first = r.cohort_index(s.cohort);
      for (const auto& a : s.answers) entry.second[a.item] = a.answer;
    }
    for (const std::string& x : other)
      r.notes.push_back("questionnaire answers to " + x + " left out (the study analyses " + instrument + " v" + version + ")");
    auto ins_it = o.instruments.find(instrument);
    if (!instrument.empty() && (ins_it == o.instruments.end() || ins_it->second.version != version)) {
      r.notes.push_back("questionnaire " + instrument + " v" + version +
                        ": instrument file not available, face validity not analysed");
    } else if (!instrument.empty()) {
      const Instrument& ins = ins_it->second;
      FaceValidity fv;
      fv.instrument = ins.id;
      fv.version = ins.version;
      fv.participants = static_cast<int>(by_participant.size());
      std::vector<int> scales;
      std::vector<bool> reverse;
      for (const QuestionnaireItem& q : ins.items) {
        ItemStudy it;
        it.id = q.id;
        it.text = q.text;
        it.domain = q.domain;
        it.scale = q.scale;
        it.reverse_scored = q.reverse_scored;
        it.scored.assign(nc, {});
        it.declined.assign(nc, 0);
        fv.items.push_back(it);
        scales.push_back(q.scale);
        reverse.push_back(q.reverse_scored);
      }
      std::vector<std::vector<std::vector<std::optional<int>>>> rows_by_cohort(nc);
      std::vector<std::vector<std::optional<int>>> rows;
      for (const auto& [key, entry] : by_participant) {
        std::vector<std::optional<int>> row;
        for (size_t i = 0; i < ins.items.size(); ++i) {
          auto a = entry.second.find(ins.items[i].id);
          const std::optional<int> v = a == entry.second.end() ? std::nullopt : a->second;
          row.push_back(v);
          ItemStudy& it = fv.items[i];
          if (v) it.scored[static_cast<size_t>(entry.first)].push_back(it.reverse_scored ? it.scale + 1 - *v : *v);
          else ++it.declined[static_cast<size_t>(entry.first)];
        }
        rows.push_back(row);
        rows_by_cohort[static_cast<size_t>(entry.first)].push_back(row);
      }
      for (ItemStudy& it : fv.items)
        for (size_t c = 0; c < nc; ++c) {
          it.summary.push_back(stats::summarize(it.scored[c]));
          int fav = 0;
          for (double v : it.scored[c]) fav += v >= it.scale - 1 ? 1 : 0;
          it.share_favourable.push_back(it.scored[c].empty() ? std::nan("") : static_cast<double>(fav) / static_cast<double>(it.scored[c].size()));
        }
      fv.alpha = stats::cronbach_alpha(rows, scales, reverse);
      for (size_t c = 0; c < nc; ++c) fv.alpha_by_cohort.push_back(stats::cronbach_alpha(rows_by_cohort[c], scales, reverse));
      r.face = fv;
    }
  }

  // Learning curves and CUSUM over the headline metrics.
  const int expert = r.cohort_index("expert");
  for (const MetricStudy& m : r.metrics) {
    if (!m.info.headline) continue;
    LearningCurve lc;
    lc.metric = m.info.id;
    lc.lower_is_better = m.info.lower_is_better;
    std::set<int64_t> attempts;
    for (const SessionScore& s : r.included)
      if (s.attempt) attempts.insert(*s.attempt);
    lc.attempts.assign(attempts.begin(), attempts.end());
    if (expert >= 0 && !m.values[static_cast<size_t>(expert)].empty()) {
      lc.expert_q1 = m.summary[static_cast<size_t>(expert)].q1;
      lc.expert_q3 = m.summary[static_cast<size_t>(expert)].q3;
    }
    auto prof = o.proficiency.find(m.info.id);
    if (prof != o.proficiency.end()) {
      lc.proficiency = prof->second;
      lc.proficiency_source = "given";
    } else if (lc.expert_q1) {
      lc.proficiency = m.info.lower_is_better ? *lc.expert_q3 : *lc.expert_q1;
      lc.proficiency_source = m.info.lower_is_better ? "expert q3" : "expert q1";
    }
    lc.median.assign(nc, std::vector<std::optional<double>>(lc.attempts.size()));
    lc.improved.assign(nc, std::nullopt);
    for (size_t c = 0; c < nc; ++c) {
      for (size_t ai = 0; ai < lc.attempts.size(); ++ai) {
        std::vector<double> v;
        for (const SessionScore& s : r.included) {
          if (s.cohort != r.cohorts[c] || s.attempt != lc.attempts[ai]) continue;
          const auto x = value_of(s, m.info.id);
          if (x && std::isfinite(*x)) v.push_back(*x);
        }
        if (!v.empty()) lc.median[c][ai] = stats::median(v);
      }
      std::optional<double> first, last;
      for (const auto& x : lc.median[c])
        if (x) { if (!first) first = x; last = x; }
      int with = 0;
      for (const auto& x : lc.median[c]) with += x ? 1 : 0;
      if (with >= 2) lc.improved[c] = better(*last, *first, m.info.lower_is_better);
    }
    // Participants in session order (sorted by cohort, participant, attempt).
    for (const SessionScore& s : r.included) {
      const auto x = value_of(s, m.info.id);
      if (!s.attempt || !x || !std::isfinite(*x)) continue;
      const int c = r.cohort_index(s.cohort);
      if (lc.participants.empty() || lc.participants.back().participant != s.participant ||
          lc.participants.back().cohort != c)
        lc.participants.push_back({s.participant, c, {}, {}});
      lc.participants.back().points.push_back({*s.attempt, *x});
    }
    if (lc.proficiency)
      for (ParticipantCurve& pc : lc.participants) {
        std::vector<bool> fail;
        for (const auto& [a, v] : pc.points) fail.push_back(better(*lc.proficiency, v, m.info.lower_is_better));
        pc.cusum = stats::cusum(fail, o.cusum);
      }
    r.learning.push_back(std::move(lc));
  }
  return r;
}

}  // namespace scoring
