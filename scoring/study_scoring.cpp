#include "scoring/study_scoring.hpp"

#include <atomic>
#include <exception>
#include <thread>

#include "record/fingerprint.hpp"
#include "record/session_reader.hpp"
#include "scoring/score.hpp"
#include "scoring/study_input.hpp"


namespace scoring {

std::vector<ScoredSession> score_sessions(const std::vector<std::string>& dbs, const StudyScoringOptions& o) {
  std::vector<ScoredSession> out(dbs.size());
  if (dbs.empty()) return out;
  const ScoringConfig cfg =
      o.config_path.empty() ? default_scoring_config(o.data_dir) : load_scoring_config(o.config_path);
  int jobs = o.jobs > 0 ? o.jobs : record::usable_cpus();
  jobs = std::min<int>(jobs, static_cast<int>(dbs.size()));
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i; (i = next.fetch_add(1)) < dbs.size();) {
      ScoredSession& s = out[i];
      s.path = dbs[i];
      try {
        const ScoreResult r = score_session(dbs[i], cfg, o.with_replay);
        std::string json = to_json(r);
        record::SessionReader reader(dbs[i]);
        const auto answers = reader.questionnaire();
        if (!answers.empty()) {
          const auto m = reader.meta();
          auto get = [&](const char* k) {
            auto it = m.find(k);
            return it == m.end() ? std::string() : it->second;
          };
          json = add_questionnaire(json, get("questionnaire_instrument"), get("questionnaire_version"), answers);
        }
        s.json = std::move(json);
      } catch (const std::exception& e) {
        s.error = e.what();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < jobs; ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  return out;
}

}  // namespace scoring
