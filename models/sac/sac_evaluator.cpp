#include <map>

#include "models/sac/sac_client.h"
#include "models/sac/sac_evaluation.h"
#include "models/sac/sac_messages.h"
#include "sims/task/metrics.h"

namespace segnav::models::sac {

void run_evaluator_loop(const SacConfig& config, ClientSession& session, const ClientOptions& o) {
  const auto& tc = config.train;
  const auto episodes = sac_episodes(config, tc.eval_scenes, tc.eval_episodes_per_scene, tc.seed + 17, 1);
  std::map<std::string, std::int64_t> scene_index;
  for (const auto& e : episodes) scene_index.emplace(e.scene_id, static_cast<std::int64_t>(scene_index.size()));
  bool done = false;
  long long steps = 0, index = 0;
  RateCap cap(tc.client_steps_per_s);
  while (!done) {
    sim::env::EvaluationHooks hooks;
    hooks.on_episode = [&](const sim::task::EpisodeOutcome& outcome) {
      const auto m = sim::task::compute_metrics(outcome, config.task.success_distance);
      EvaluationReport r;
      r.client = session.result.id;
      r.version = session.version;
      r.success = m.success;
      r.spl = m.spl;
      r.soft_spl = m.soft_spl;
      r.steps = m.steps;
      r.collisions = m.collisions;
      r.scene = scene_index[outcome.scene_id];
      r.episode = index++;
      session.link.send(r.encode(), kTagEvaluation);
      ++session.result.messages;
      ++session.result.episodes;
    };
    hooks.on_step = [&](sim::env::VectorEnv&) {
      cap.tick();
      session.poll();
      if (o.max_messages >= 0 && session.result.messages >= o.max_messages) {
        session.result.ended = "max_messages";
        done = true;
      } else if (++steps % 32 == 0 && session.stop_raised()) {
        session.result.ended = "stop";
        done = true;
      }
      return !done;
    };
    evaluate_sac(session.policy, config, episodes, tc.envs_per_worker, 1, torch::kCPU, true, hooks);
  }
  EvaluationReport goodbye;
  goodbye.client = session.result.id;
  goodbye.episode = kGoodbye;
  session.link.send(goodbye.encode(), kTagEvaluation);
}

}  // namespace segnav::models::sac
