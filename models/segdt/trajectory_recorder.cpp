#include "models/segdt/trajectory_recorder.h"

#include <torch/torch.h>

#include <algorithm>
#include <map>

#include "models/core/checkpoint.h"
#include "models/core/torch_runtime.h"
#include "models/policy/goalreacher.h"
#include "sims/core/check.h"
#include "sims/env/evaluation.h"
#include "sims/task/metrics.h"

namespace segnav::models::segdt {
namespace {

using sim::dataset::Trajectory;

// Acts for the teacher and records what every environment saw and did; after_step() books the
// rewards and closes the finished episodes.
class RecordingAgent : public sim::env::Agent {
 public:
  RecordingAgent(const RecordRequest& r, std::shared_ptr<policy::GoalReacherNetImpl> net, float success_distance)
      : request_(r), net_(std::move(net)), device_(parse_device(r.device)), generator_(at::detail::createCPUGenerator(r.seed)),
        success_distance_(success_distance) {}

  std::string name() const override { return request_.teacher; }
  int num_actions() const { return net_ ? net_->num_actions() : request_.num_actions; }

  std::vector<sim::nav::Action> drive(sim::env::SimulatorAccess& envs) override {
    const auto& obs = envs.observations();
    const int N = envs.size(), A = num_actions();
    std::vector<sim::nav::Action> actions(static_cast<std::size_t>(N), sim::nav::Action::kStop);
    std::vector<float> probs(static_cast<std::size_t>(N * A), 0.f), values(static_cast<std::size_t>(N), 0.f);
    if (net_) {
      torch::NoGradGuard no_grad;
      if (!state_.defined() || state_.size(0) != N) state_ = net_->initial_state(N, device_);
      auto out = net_->act(net_->make_input(obs, device_), state_);
      state_ = out.state;
      auto p = torch::softmax(out.logits, 1).cpu().contiguous();
      std::copy(p.data_ptr<float>(), p.data_ptr<float>() + N * A, probs.begin());
      auto v = out.value.cpu().contiguous();
      std::copy(v.data_ptr<float>(), v.data_ptr<float>() + N, values.begin());
      actions = policy::pick_actions(out.logits, request_.sample, generator_);
    } else {
      for (int e = 0; e < N; ++e) {
        if (envs.env(e).idle()) continue;
        actions[static_cast<std::size_t>(e)] = envs.env(e).oracle_action();
        const int a = static_cast<int>(actions[static_cast<std::size_t>(e)]);
        SEGNAV_CHECK(a < A, "the follower chose action " + std::to_string(a) + " outside the " + std::to_string(A) +
                                "-action space");
        probs[static_cast<std::size_t>(e * A + a)] = 1.f;
      }
    }
    open_.resize(static_cast<std::size_t>(N));
    for (int e = 0; e < N; ++e) {
      auto& env = envs.env(e);
      if (env.idle()) continue;
      auto& t = open_[static_cast<std::size_t>(e)];
      const auto k = static_cast<std::size_t>(e);
      if (obs.episode_start[k]) t = Trajectory{};
      record_step(t, env, obs, e, static_cast<int>(actions[k]), probs.data() + k * A, values[k], A);
    }
    return actions;
  }

  void after_step(const sim::env::ObservationBatch& obs) {
    for (std::size_t e = 0; e < open_.size(); ++e) {
      auto& t = open_[e];
      if (t.steps() == 0) continue;
      t.reward.back() = obs.reward[e];
      if (!obs.done[e]) continue;
      SEGNAV_ASSERT(obs.outcome[e].has_value());
      const auto metrics = sim::task::compute_metrics(*obs.outcome[e], success_distance_);
      t.success = metrics.success > 0.5f;
      t.spl = metrics.spl;
      if (!net_) {  // the follower's value: the discounted return
        float g = 0;
        for (int s = t.steps() - 1; s >= 0; --s) t.value[static_cast<std::size_t>(s)] = g = t.reward[static_cast<std::size_t>(s)] + request_.gamma * g;
      }
      finished.push_back(std::move(t));
      t = Trajectory{};
    }
  }

  std::vector<Trajectory> finished;

 private:
  RecordRequest request_;
  std::shared_ptr<policy::GoalReacherNetImpl> net_;
  torch::Device device_;
  torch::Generator generator_;
  float success_distance_;
  torch::Tensor state_;
  std::vector<Trajectory> open_;
};

}  // namespace

std::vector<Trajectory> record_trajectories(const RecordRequest& request, const std::function<void(int, int)>& progress) {
  SEGNAV_CHECK(request.teacher == "goalreacher" || request.teacher == "spf",
               "--teacher: goalreacher or spf, not '" + request.teacher + "'");
  SEGNAV_CHECK(request.episodes >= 1, "--episodes must be at least 1");
  auto task = sim::task::TaskConfig::objectgoal();
  if (!request.task_config.empty()) task = sim::task::TaskConfig::load(request.task_config, sim::task::TaskKind::kObjectGoal);
  task.camera.width = request.width;
  task.camera.height = request.height;
  task.rgb = true;
  task.validate();

  std::shared_ptr<policy::GoalReacherNetImpl> net;
  if (request.teacher == "goalreacher") {
    const auto meta = read_checkpoint_meta(request.teacher_checkpoint, "goalreacher");
    net = std::make_shared<policy::GoalReacherNetImpl>(policy::GoalReacherConfig::from_json(meta.config).model);
    load_checkpoint(request.teacher_checkpoint, "goalreacher", *net, nullptr);
    net->to(parse_device(request.device));
    net->eval();
  }
  sim::env::DatasetRequest episodes;
  episodes.scenes = request.scenes;
  episodes.count = request.episodes;
  episodes.seed = request.seed;
  episodes.threads = request.threads;
  const auto dataset = sim::env::generate_dataset(task, episodes);
  RecordingAgent agent(request, net, task.success_distance);
  sim::env::EvaluationConfig config;
  config.task = task;
  config.envs = request.envs;
  config.threads = request.threads;
  config.seed = request.seed;
  sim::env::EvaluationHooks hooks;
  const int total = static_cast<int>(dataset.episodes.size());
  hooks.on_step = [&](sim::env::VectorEnv& envs) {
    const auto before = agent.finished.size();
    agent.after_step(envs.observations());
    if (progress && agent.finished.size() != before) progress(static_cast<int>(agent.finished.size()), total);
    return true;
  };
  sim::env::evaluate(config, dataset.episodes, agent, hooks);
  auto out = std::move(agent.finished);
  std::sort(out.begin(), out.end(), [](const Trajectory& a, const Trajectory& b) {
    return std::tie(a.scene_id, a.episode_id) < std::tie(b.scene_id, b.episode_id);
  });
  return out;
}

void record_step(Trajectory& t, const sim::env::Environment& env, const sim::env::ObservationBatch& obs, int e,
                 int action, const float* probs, float value, int num_actions) {
  if (t.steps() == 0) {
    t.scene_id = env.episode().scene_id;
    t.episode_id = env.episode().episode_id;
    t.goal_category = env.goal_category();
    t.width = obs.width;
    t.height = obs.height;
    t.num_actions = num_actions;
  }
  const auto k = static_cast<std::size_t>(e);
  const std::size_t px = static_cast<std::size_t>(obs.width) * obs.height;
  t.add_step(obs.get<std::uint8_t>("rgb").data() + k * px * 3, obs.get<float>("depth").data() + k * px,
             obs.get<std::uint8_t>("semantic").data() + k * px, action, obs.get<std::int32_t>("previous_action")[k],
             env.steps(), probs, value, 0.f);
}

}  // namespace segnav::models::segdt
