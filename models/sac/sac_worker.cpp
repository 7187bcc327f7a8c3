#include <algorithm>
#include <array>

#include "models/sac/sac_client.h"
#include "models/sac/sac_evaluation.h"
#include "models/sac/sac_messages.h"
#include "models/sac/sac_observation.h"
#include "sims/core/check.h"
#include "sims/env/scene_library.h"
#include "sims/env/vector_env.h"
#include "sims/task/metrics.h"

namespace segnav::models::sac {

void run_worker_loop(const SacConfig& config, ClientSession& session, const ClientOptions& o) {
  const auto& tc = config.train;
  const auto scenes = sim::env::scene_list(tc.scenes);
  SEGNAV_CHECK(!scenes.empty(), "train.scenes '" + tc.scenes + "' holds no scene");
  const int envs = tc.envs_per_worker;
  const std::int64_t id = session.result.id;
  long long rotation = 0;
  auto make_envs = [&] {
    sim::env::VectorEnvConfig vc;
    vc.task = config.task;
    vc.sensors = sac_sensors(config.task);
    vc.threads = 1;
    vc.seed = tc.seed * 1000003 + static_cast<std::uint64_t>(id) * 1009 + static_cast<std::uint64_t>(rotation);
    const long long first = (id - 1) * envs + rotation * envs * std::max(1, tc.workers);
    for (int k = 0; k < envs; ++k)
      vc.scene_ids.push_back(scenes[static_cast<std::size_t>((first + k) % static_cast<long long>(scenes.size()))]);
    return std::make_unique<sim::env::VectorEnv>(vc);
  };
  auto env = make_envs();
  FrameStacker stack(envs, config.model.frame_stack, config.task.camera.height, config.task.camera.width,
                     config.sensor_size());
  stack.push(env->observations());
  const TransitionCodec codec(config);
  TransitionChunk chunk;
  chunk.client = id;
  chunk.records.resize(static_cast<std::size_t>(codec.records_per_chunk()));
  std::vector<float> returns(static_cast<std::size_t>(envs), 0.f);
  std::vector<std::uint8_t> starts(static_cast<std::size_t>(envs));
  std::vector<std::array<float, 2>> commands(static_cast<std::size_t>(envs));
  long long steps_since_rotation = 0;
  RateCap cap(tc.client_steps_per_s);
  const std::size_t frame_bytes = static_cast<std::size_t>(config.task.camera.height) * config.task.camera.width * 3;
  while (true) {
    for (int t = 0; t < tc.chunk_steps; ++t) {
      session.poll();
      starts = env->observations().episode_start;
      const auto actions = session.policy->act(stack.frames(), stack.sensors(), false).contiguous();
      const auto* a = actions.data_ptr<float>();
      for (int i = 0; i < envs; ++i) {
        auto& r = chunk.records[static_cast<std::size_t>(t * envs + i)];
        r.frame.assign(stack.newest_frame(i), stack.newest_frame(i) + frame_bytes);
        r.sensors.assign(stack.newest_sensors(i), stack.newest_sensors(i) + config.sensor_size());
        r.action[0] = a[2 * i];
        r.action[1] = a[2 * i + 1];
        r.env = i;
        r.episode_start = starts[static_cast<std::size_t>(i)];
        commands[static_cast<std::size_t>(i)] = velocity_command(a + 2 * i, config.task);
      }
      const auto& obs = env->step_continuous(commands);
      for (int i = 0; i < envs; ++i) {
        const auto k = static_cast<std::size_t>(i);
        auto& r = chunk.records[static_cast<std::size_t>(t * envs + i)];
        r.reward = obs.reward[k];
        returns[k] += r.reward;
        r.episode_end = obs.done[k];
        r.episode_return = r.success = r.spl = 0;
        if (obs.done[k] && obs.outcome[k]) {
          const auto m = sim::task::compute_metrics(*obs.outcome[k], config.task.success_distance);
          r.episode_return = returns[k];
          r.success = m.success;
          r.spl = m.spl;
          returns[k] = 0;
          ++session.result.episodes;
        }
      }
      stack.push(obs);
      cap.tick();
    }
    chunk.sequence = session.result.messages;
    chunk.version = session.version;
    session.link.send(codec.encode(chunk), kTagTransitions);
    ++session.result.messages;
    session.result.transitions += static_cast<long long>(chunk.records.size());
    if (o.max_messages >= 0 && session.result.messages >= o.max_messages) {
      session.result.ended = "max_messages";
      break;
    }
    if (session.stop_raised()) {
      session.result.ended = "stop";
      break;
    }
    steps_since_rotation += tc.chunk_steps;
    if (tc.scene_rotation_steps > 0 && steps_since_rotation >= tc.scene_rotation_steps) {
      ++rotation;
      steps_since_rotation = 0;
      env = make_envs();
      std::fill(returns.begin(), returns.end(), 0.f);
      stack.push(env->observations());
    }
  }
  chunk.sequence = kGoodbye;
  session.link.send(codec.encode(chunk), kTagTransitions);
}

}  // namespace segnav::models::sac
