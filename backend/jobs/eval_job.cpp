// The "eval" job kind: an agent of the agent registry (models/agents/: the oracles, random, a
// GoalReacher checkpoint on ground-truth or predicted goal masks, a SegDT checkpoint that segments
// for itself, L-sTDE) on an episode set, streaming one environment live and reporting every
// episode's metrics; the agents' options are the job's fields, made from the registry. With a
// segmenter checkpoint the single-frame segmenter labels every frame: its goal mask streams as
// baseline_mask, SegDT's as predicted_mask, each with its IoU to the ground truth per frame and
// per episode.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "backend/cli/provenance.h"
#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "backend/media/episode_video.h"
#include "backend/media/mask_runs.h"
#include "backend/media/stored_episode.h"
#include "models/agents/agent_registry.h"
#include "models/core/test_ledger.h"
#include "models/core/torch_runtime.h"
#include "models/rl/checkpoint.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/lstde/lstde_agent.h"
#include "models/segdt/segdt_agent.h"
#include "sims/core/text.h"
#include "sims/env/evaluation.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

// Runs the wrapped agent, then `after` with the observations it acted on: the environments still
// show those frames, so anything streamed here pairs each frame with the predictions made on it.
class AfterActAgent : public sim::env::Agent {
 public:
  using Hook = std::function<void(sim::env::SimulatorAccess&, const std::vector<sim::nav::Action>&)>;
  // `extra_sensors`: filled besides the wrapped agent's (the streamed ones); `suite`: what the
  // wrapped agent reads when it names nothing.
  AfterActAgent(sim::env::Agent& inner, Hook after, std::vector<std::string> extra_sensors = {},
                std::vector<std::string> suite = {})
      : inner_(inner), after_(std::move(after)), extra_(std::move(extra_sensors)), suite_(std::move(suite)) {}
  std::string name() const override { return inner_.name(); }
  std::vector<std::string> sensors() const override {
    if (extra_.empty()) return inner_.sensors();
    return models::seg::merge_sensors(inner_.sensors().empty() ? suite_ : inner_.sensors(), extra_);
  }
  std::vector<sim::nav::Action> drive(sim::env::SimulatorAccess& sim) override {
    auto actions = inner_.drive(sim);
    after_(sim, actions);
    return actions;
  }

 private:
  sim::env::Agent& inner_;
  Hook after_;
  std::vector<std::string> extra_, suite_;
};

// The goal mask of environment `e` in a batch of category maps (empty: none).
std::vector<std::uint8_t> goal_mask_of(const std::vector<std::uint8_t>& maps, int e, sim::env::Environment& env) {
  const std::size_t px = env.goal_mask().size();
  if (maps.size() < (static_cast<std::size_t>(e) + 1) * px) return {};
  return models::seg::category_mask(maps.data() + static_cast<std::size_t>(e) * px, px, env.goal_category());
}

// Pose and the throttled images of one environment on DDS: RGB, the goal masks, and the image
// sensors streamed by name (as the live view shows them, rgb8 on image/<sensor>).
void publish_live(JobContext& job, sim::env::Environment& env, const std::vector<std::uint8_t>& predicted,
                  const std::vector<sim::env::SensorSpec>& sensor_streams) {
  auto* t = job.telemetry();
  if (!t) return;
  const auto& p = env.pose();
  t->pose(p.position.x(), p.position.y(), p.position.z(), 0, std::sin(p.yaw / 2), 0, std::cos(p.yaw / 2));
  const auto& f = env.frame();
  // The image streams run at one throttled rate: build the masks only when RGB went out.
  if (!f.rgb.empty() && !t->image("rgb", f.height, f.width, "rgb8", f.rgb.data(), f.rgb.size())) return;
  auto mono = [](const std::vector<std::uint8_t>& mask) {
    std::vector<std::uint8_t> out(mask.size());
    for (std::size_t k = 0; k < mask.size(); ++k) out[k] = mask[k] ? 255 : 0;
    return out;
  };
  const auto truth = mono(env.goal_mask());
  t->image("goal_mask", f.height, f.width, "mono8", truth.data(), truth.size());
  if (!predicted.empty()) {
    const auto mask = mono(predicted);
    t->image("predicted_mask", f.height, f.width, "mono8", mask.data(), mask.size());
  }
  std::vector<std::uint8_t> reading;
  for (const auto& spec : sensor_streams) {
    cv::Mat rgb;
    cv::cvtColor(FrameComposer::sensor_image(spec, env, reading), rgb, cv::COLOR_BGR2RGB);
    t->image(spec.name, rgb.rows, rgb.cols, "rgb8", rgb.data, rgb.total() * 3);
  }
}

// L-sTDE's layout as the agent read it this step, for environment `shown`: the goal row of the
// layout expectation w, the layout gap D and whether sTDE acted on it, on DDS (topic layout) every
// step and, when `to_store`, to the store (metric "layout", the row per category name).
void publish_layout(JobContext& job, long long env_step, int shown, sim::env::Environment& env,
                    const models::lstde::LayoutReading& reading, bool to_store) {
  if (auto* t = job.telemetry())
    t->layout({env.episode().episode_id, env.steps(), reading.gap, reading.stde_active, reading.goal_row,
               reading.fact_probs, reading.counterfactual_probs});
  if (!to_store) return;
  nlohmann::json row = nlohmann::json::object();
  for (std::size_t k = 0; k < reading.goal_row.size(); ++k)
    if (sim::is_goal_category(static_cast<sim::CategoryId>(k)) || reading.goal_row[k] >= 0.01)
      row[std::string(sim::category_info(static_cast<sim::CategoryId>(k)).name)] = reading.goal_row[k];
  // a's and a-bar's action distributions, by action name: what the agent would do with all it
  // sees and with its experience alone
  auto by_action = [](const std::vector<double>& probs) {
    nlohmann::json out = nlohmann::json::object();
    for (std::size_t a = 0; a < probs.size(); ++a)
      out[sim::nav::action_name(static_cast<sim::nav::Action>(a))] = probs[a];
    return out;
  };
  job.metric("layout", env_step,
             {{"env", shown}, {"episode_id", env.episode().episode_id}, {"goal", env.episode().object_category},
              {"step", env.steps()}, {"gap", reading.gap},
              {"stde_active", reading.stde_active}, {"goal_row", row},
              {"a", by_action(reading.fact_probs)}, {"abar", by_action(reading.counterfactual_probs)}});
}

// Where the layout prior expects the goal, for the map: the instances in the scene of the three
// object categories (not structure, not the goal itself) that the goal row of w rates highest.
std::vector<Eigen::Vector3f> expected_goal_places(sim::env::Environment& env, const std::vector<double>& goal_row) {
  using namespace sim::category;
  static const std::set<sim::CategoryId> structure = {kVoid,   kWall,    kFloor,  kDoor,     kWindow,   kCeiling,
                                                      kColumn, kBeam,    kRailing, kStairs,  kLighting, kPicture,
                                                      kCurtain, kBlinds, kMisc,   kObjects,  kUnlabeled};
  std::vector<std::pair<double, sim::CategoryId>> ranked;
  for (std::size_t c = 0; c < goal_row.size(); ++c) {
    const auto id = static_cast<sim::CategoryId>(c);
    if (!structure.count(id) && id != env.goal_category()) ranked.push_back({goal_row[c], id});
  }
  std::sort(ranked.rbegin(), ranked.rend());
  std::vector<Eigen::Vector3f> places;
  for (std::size_t k = 0; k < std::min<std::size_t>(3, ranked.size()); ++k)
    for (int instance : env.assets().instances_of(ranked[k].second)) places.push_back(env.assets().instance_center(instance));
  return places;
}

// The eval job's inputs to the agent registry: its checkpoint (learned agents only; the
// layout-guided oracles take their default config's cues here), the segmenter and where the goal
// masks come from ("predicted": SegDT's own, any other agent's the segmenter's).
models::agents::AgentInputs agent_inputs(const nlohmann::json& c) {
  const auto& entry = models::agents::builtin_agents().get(c["agent"].get<std::string>());
  models::agents::AgentInputs inputs;
  if (entry.learned()) inputs.checkpoint = server_path(c["checkpoint"], "checkpoint");
  inputs.segmenter = server_path(c["segmenter"], "segmenter");
  using models::agents::MaskSource;
  if (c["goal_masks"].get<std::string>() == "predicted")
    inputs.masks = entry.name == "segdt" ? MaskSource::kOwn : MaskSource::kSegmenter;
  inputs.threads = c["threads"].get<int>();
  inputs.seed = static_cast<std::uint64_t>(c["seed"].get<int>()) + 1;
  inputs.watch_counterfactual = true;  // the layout panel shows a-bar beside a
  return inputs;
}

// The chosen agent's options from the job's fields (its files resolved on the server).
nlohmann::json agent_options(const nlohmann::json& c) {
  const auto& entry = models::agents::builtin_agents().get(c["agent"].get<std::string>());
  nlohmann::json options = nlohmann::json::object();
  for (const auto& key : entry.options.names()) options[key] = c[key];
  if (options.contains("counterfactual")) options["counterfactual"] = server_path(c["counterfactual"], "counterfactual");
  return options;
}

std::string config_field(const std::string& key) { return "config." + key; }

// At submit, what cannot work is refused naming its field, instead of becoming a failed job: a
// learned agent's checkpoint that is missing or another model's, a camera other than the one it
// was trained with, a missing segmenter or counterfactual file, a second test evaluation without
// `again` (when the scene set says so; an episode file is checked in the job). A width or height
// left at 0 takes the checkpoint's camera, else 128.
void complete_eval_config(nlohmann::json& config, const std::string&) {
  const auto refuse = [](const std::string& field, const std::string& why) {
    throw ConfigError("config." + field, "config." + field + ": " + why);
  };
  const auto server_file = [&](const char* field) {
    std::string path;
    try {
      path = server_path(config[field], field);
    } catch (const Error& e) {
      refuse(field, e.what());
    }
    if (!path.empty() && !std::filesystem::is_regular_file(path)) refuse(field, "no file " + path + " on the server");
    return path;
  };
  const std::string agent = config["agent"].get<std::string>();
  const auto& entry = models::agents::builtin_agents().get(agent);
  const bool learned = entry.learned();
  server_file("segmenter");
  nlohmann::json trained;
  if (learned) {
    const std::string checkpoint = server_file("checkpoint");
    if (checkpoint.empty()) refuse("checkpoint", "agent " + agent + " needs a checkpoint");
    try {
      models::rl::read_checkpoint_meta(checkpoint, entry.checkpoint_model);
    } catch (const Error& e) {
      refuse("checkpoint", e.what());
    }
    trained = models::rl::checkpoint_task(checkpoint);
    if (entry.options.has("counterfactual")) server_file("counterfactual");
  }
  for (const char* key : {"width", "height"}) {
    const int asked = config[key].get<int>();
    const int camera = trained.is_object() && trained.contains(key) ? trained[key].get<int>() : 0;
    if (asked == 0) {
      config[key] = camera > 0 ? camera : 128;
    } else if (camera > 0 && asked != camera) {
      refuse(key, std::to_string(asked) + " differs from the camera " + config["checkpoint"].get<std::string>() +
                      " was trained with (" + key + " " + std::to_string(camera) + "); leave it at 0 to take the checkpoint's");
    }
  }
  if (!learned || !config["episodes_file"].get<std::string>().empty() ||
      !models::touches_test_split(config["scenes"].get<std::string>()))
    return;
  try {
    models::check_test_evaluation({server_path(config["checkpoint"], "checkpoint")}, config["again"].get<std::string>(), "again");
  } catch (const Error& e) {
    refuse("again", e.what());
  }
}

int run_eval(JobContext& job) {
  const auto& c = job.config();
  const auto task = job_task_config(c);
  const auto dataset = job_episodes(job, task);

  sim::env::EvaluationConfig ec;
  ec.task = task;
  ec.scenes = job_scene_search(job);
  ec.envs = c["envs"].get<int>();
  ec.threads = c["threads"].get<int>();
  ec.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
  const auto inputs = agent_inputs(c);
  const auto options = agent_options(c);
  // The test ledger (models/core/test_ledger.h): a learned agent's checkpoints (and setting II's
  // counterfactual) on test scenes.
  const auto tested = models::touches_test_split(dataset.episodes)
                          ? models::agents::evaluated_checkpoints(c["agent"].get<std::string>(), options, inputs)
                          : std::vector<std::string>{};
  models::check_test_evaluation(tested, c["again"].get<std::string>(), "again");
  const auto& entry = models::agents::builtin_agents().get(c["agent"].get<std::string>());
  if (entry.camera_from_checkpoint && !inputs.checkpoint.empty()) {
    const auto trained = models::rl::checkpoint_task(inputs.checkpoint);
    for (const char* key : {"width", "height"})
      SEGNAV_CHECK(!trained.contains(key) || trained[key].get<int>() == c[key].get<int>(),
                   std::string(key) + " " + std::to_string(c[key].get<int>()) + " differs from the camera " +
                       inputs.checkpoint + " was trained with (" + key + " " + std::to_string(trained.value(key, 0)) +
                       "); set the job's width and height to the checkpoint's");
  }
  if (entry.learned() || !inputs.segmenter.empty()) models::configure_torch(ec.threads);
  auto built = models::agents::build_agent(entry.name, options, inputs, ec.task, config_field);
  job.log(built.description + " (agent " + built.label + ")");
  auto agent = std::move(built.agent);
  models::segdt::SegDTAgent* segdt = built.segdt;
  models::lstde::LstdeAgent* lstde = built.lstde;
  const bool segdt_predicts = segdt && inputs.masks == models::agents::MaskSource::kOwn;
  // The single-frame segmenter labels every frame: the agent's input (the registry's wrapper when
  // the agent acts on its masks) or the baseline beside it.
  models::seg::PredictedMaskAgent* baseline = built.predicted;
  if (!inputs.segmenter.empty() && !baseline) {
    ec.task.rgb = true;
    auto segmenter = models::seg::Segmenter::load(inputs.segmenter);
    job.log("segmenter " + inputs.segmenter + " (" + std::to_string(segmenter->config().model.resolution) + " px)");
    auto wrapped = std::make_unique<models::seg::PredictedMaskAgent>(std::move(agent), segmenter, false);
    baseline = wrapped.get();
    agent = std::move(wrapped);
  }

  const double stream_fps = c["stream_fps"].get<double>(), steps_per_s = c["steps_per_s"].get<double>();
  const auto sensor_streams = FrameComposer::sensor_streams_from(c["streams"].get<std::string>());
  const auto stream_specs = sim::env::resolve_sensors(ec.task, sensor_streams);
  FrameComposer composer(80, stream_specs);
  if (auto* t = job.telemetry())
    for (const auto& s : sensor_streams) t->offer_image(s);
  const auto start = Clock::now();
  auto next_frame = start;
  long long vector_steps = 0, env_steps = 0;
  std::vector<sim::task::EpisodeOutcome> outcomes;

  // Every episode's camera poses and actions, step by step, for replay (store::Store::add_trajectory).
  const int trajectory_cap = c["trajectory_cap"].get<int>(), record_videos = c["record_videos"].get<int>();
  std::map<std::pair<std::string, std::string>, nlohmann::json> recording;
  auto record = [&](sim::env::SimulatorAccess& envs, const std::vector<sim::nav::Action>& actions) {
    if (trajectory_cap <= 0 && record_videos <= 0) return;
    for (int i = 0; i < envs.size(); ++i) {
      auto& env = envs.env(i);
      if (env.idle()) continue;
      const auto& e = env.episode();
      auto& t = recording[{e.scene_id, e.episode_id}];
      if (t.is_null())
        t = {{"scene_id", e.scene_id}, {"episode_id", e.episode_id}, {"goal_category", e.object_category},
             {"poses", nlohmann::json::array()}, {"actions", nlohmann::json::array()}};
      const auto pose = env.camera_pose();
      t["poses"].push_back({pose.position.x(), pose.position.y(), pose.position.z(), pose.yaw, pose.pitch});
      t["actions"].push_back(static_cast<std::size_t>(i) < actions.size() ? static_cast<int>(actions[static_cast<std::size_t>(i)]) : -1);
      // The predicted masks themselves, as run lengths, so that a video shows them (media/episode_video.h).
      if (segdt_predicts) {
        t["predicted_iou"].push_back(segdt->last_goal_iou()[static_cast<std::size_t>(i)]);
        t["predicted_mask"].push_back(media::mask_to_runs(goal_mask_of(segdt->last_prediction(), i, env)));
      }
      if (baseline) {
        t["baseline_iou"].push_back(baseline->last_goal_iou()[static_cast<std::size_t>(i)]);
        t["baseline_mask"].push_back(media::mask_to_runs(goal_mask_of(baseline->last_prediction(), i, env)));
      }
      if (lstde) t["layout_gap"].push_back(lstde->layout()[static_cast<std::size_t>(i)].gap);
    }
  };

  // The first record_videos episodes' videos, written as they finish into DATA/videos/<job id>/.
  int videos_written = 0;
  std::unique_ptr<media::ReplayRenderer> video_renderer;
  auto write_video = [&](const nlohmann::json& trajectory, int number) {
    if (!video_renderer) video_renderer = std::make_unique<media::ReplayRenderer>(job.data_dir());
    const std::string scene = trajectory["scene_id"], episode = trajectory["episode_id"];
    const std::string name = media::episode_video_name(scene, episode, "mp4");
    const auto path = std::filesystem::path(media::job_video_dir(job.data_dir(), job.job_id())) / name;
    const int frames = media::write_episode_video(*video_renderer, job.config(), trajectory, path.string(), {});
    job.metric("video", number, {{"file", name}, {"frames", frames}, {"scene_id", scene}, {"episode_id", episode},
                                 {"url", "/api/jobs/" + std::to_string(job.job_id()) + "/videos/" + name}});
  };

  AfterActAgent streaming(*agent, [&](sim::env::SimulatorAccess& envs, const std::vector<sim::nav::Action>& actions) {
    record(envs, actions);
    int shown = -1;
    for (int i = 0; i < envs.size() && shown < 0; ++i)
      if (!envs.env(i).idle()) shown = i;
    if (shown < 0) return;
    auto& env = envs.env(shown);
    const auto predicted = segdt_predicts ? goal_mask_of(segdt->last_prediction(), shown, env) : std::vector<std::uint8_t>{};
    publish_live(job, env, predicted, stream_specs);
    const auto now = Clock::now();
    const bool frame_due = stream_fps > 0 && now >= next_frame;
    if (lstde) publish_layout(job, env_steps, shown, env, lstde->layout()[static_cast<std::size_t>(shown)], frame_due);
    if (!frame_due) return;
    if (lstde) composer.set_map_marks(expected_goal_places(env, lstde->layout()[static_cast<std::size_t>(shown)].goal_row));
    next_frame = now + std::chrono::microseconds(static_cast<long long>(1e6 / stream_fps));
    nlohmann::json step = {{"env", shown}, {"distance", env.distance_to_goal()}, {"goal_fraction", env.goal_fraction()}};
    StreamedMask shown_predicted, shown_baseline;
    if (segdt_predicts) {
      shown_predicted = {&predicted, segdt->last_goal_iou()[static_cast<std::size_t>(shown)]};
      if (shown_predicted.iou >= 0) step["predicted_iou"] = shown_predicted.iou;
    }
    const auto baseline_mask = baseline ? goal_mask_of(baseline->last_prediction(), shown, env) : std::vector<std::uint8_t>{};
    if (baseline && !baseline_mask.empty()) {
      shown_baseline = {&baseline_mask, baseline->last_goal_iou()[static_cast<std::size_t>(shown)]};
      if (shown_baseline.iou >= 0) step["goal_iou"] = shown_baseline.iou;
    }
    composer.stream(job, env, shown_predicted, shown_baseline);
    job.metric("step", env_steps, step);
  }, sensor_streams, sim::env::default_sensors(ec.task));

  sim::env::EvaluationHooks hooks;
  hooks.on_episode = [&](const sim::task::EpisodeOutcome& o) {
    outcomes.push_back(o);
    const auto m = sim::task::compute_metrics(o, task.success_distance);
    auto episode = sim::task::to_json(o, m);
    const double predicted_iou = segdt_predicts ? segdt->episode_iou().iou(o.scene_id, o.episode_id) : -1;
    const double baseline_iou = baseline ? baseline->episode_iou().iou(o.scene_id, o.episode_id) : -1;
    if (predicted_iou >= 0) episode["predicted_iou"] = predicted_iou;
    if (baseline_iou >= 0) episode["baseline_iou"] = baseline_iou;
    job.metric("episode", env_steps, episode);
    if (const auto it = recording.find({o.scene_id, o.episode_id}); it != recording.end()) {
      it->second["success"] = o.success;
      it->second["spl"] = m.spl;
      if (videos_written < record_videos) write_video(it->second, ++videos_written);
      if (trajectory_cap > 0) job.trajectory(o.scene_id, o.episode_id, it->second, trajectory_cap);
      recording.erase(it);
    }
    const auto summary = sim::task::summarise(outcomes, task.success_distance);
    auto values = sim::task::to_json(summary)["overall"];
    values["steps_per_s"] = env_steps / std::max(1e-6, std::chrono::duration<double>(Clock::now() - start).count());
    values["episodes_total"] = dataset.episodes.size();
    if (baseline) values["goal_mask_iou"] = baseline->mean_goal_iou();
    if (segdt_predicts) values["predicted_mask_iou"] = segdt->mean_goal_iou();
    if (lstde) values["mean_layout_gap"] = lstde->mean_gap();
    job.metric("summary", env_steps, values);
    if (auto* t = job.telemetry())
      t->episode({o.episode_id, o.scene_id, o.goal_category, o.success, m.spl, m.soft_spl, m.dts, o.steps, m.path_length,
                  o.collisions, predicted_iou, baseline_iou});
  };
  hooks.on_step = [&](sim::env::VectorEnv& envs) {
    ++vector_steps;
    for (int i = 0; i < envs.size(); ++i) env_steps += !envs.env(i).idle();
    if (steps_per_s > 0) std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<long long>(vector_steps * 1e6 / steps_per_s)));
    return !job.stop_requested();
  };
  const auto result = sim::env::evaluate(ec, dataset.episodes, streaming, hooks);
  auto final_summary = result.to_json(task.success_distance);
  final_summary.erase("episodes");
  if (!tested.empty()) {  // a stopped run looked at test too: it is recorded, as stopped
    nlohmann::json described = c;
    for (const char* key : {"dds", "dds_domain", "dds_linger_s", "dds_wait_s", "stream_fps", "steps_per_s", "trajectory_cap"})
      described.erase(key);
    auto recorded = models::evaluation_record(final_summary, result.outcomes.size());
    recorded["stopped"] = job.stop_requested();
    models::record_test_evaluation(tested, "eval job " + std::to_string(job.job_id()) + " " + described.dump(),
                                   cli::source_commit(),
                                   recorded, c["again"].get<std::string>());
    job.log("recorded in the test ledger (" + models::test_ledger_file(tested.front()) + ")");
  }
  job.log("evaluated " + std::to_string(result.outcomes.size()) + " episodes: " + final_summary["overall"].dump());
  return 0;
}

// The agents an eval job runs: every registered one with discrete actions.
std::vector<std::string> discrete_agents() {
  std::vector<std::string> out;
  for (const auto& e : models::agents::builtin_agents().all())
    if (e.make) out.push_back(e.name);
  return out;
}

std::vector<std::string> learned_agents() {
  std::vector<std::string> out;
  for (const auto& e : models::agents::builtin_agents().all())
    if (e.make && e.learned()) out.push_back(e.name);
  return out;
}

std::string agent_field_description() {
  std::string out = "agent:";
  for (const auto& e : models::agents::builtin_agents().all())
    if (e.make) out += " " + e.name + " (" + e.summary + ");";
  out.back() = '.';
  return out;
}

// One field per option key of the job's agents, from the registry's tables, shown with the agents
// that take it.
std::vector<FieldSpec> agent_option_fields() {
  const auto& registry = models::agents::builtin_agents();
  std::vector<FieldSpec> fields;
  for (const auto& name : discrete_agents())
    for (const auto& option : registry.get(name).options.schema()) {
      const std::string key = option["name"];
      if (std::any_of(fields.begin(), fields.end(), [&](const FieldSpec& f) { return f.name == key; })) continue;
      std::vector<std::string> takers;
      for (const auto& a : registry.agents_with(key))
        if (registry.get(a).make) takers.push_back(a);
      FieldSpec f;
      f.name = key;
      f.type = option["type"];
      f.default_value = option["default"];
      f.description = joined(takers, ", ") + ": " + option["description"].get<std::string>();
      if (option.contains("min")) f.min = option["min"].get<double>();
      if (option.contains("max")) f.max = option["max"].get<double>();
      if (option.contains("choices")) f.choices = option["choices"].get<std::vector<std::string>>();
      f.shown_when = {"agent", takers};
      fields.push_back(std::move(f));
    }
  return fields;
}

}  // namespace

void register_eval_job(JobKindRegistry& registry) {
  const auto camera_side = [](const nlohmann::json& v) {
    SEGNAV_CHECK(v.get<int>() == 0 || v.get<int>() >= 16, "0 (the checkpoint's) or at least 16 pixels");
  };
  JobKind kind;
  kind.name = "eval";
  kind.description =
      "Evaluate an agent (an oracle, random, GoalReacher, SegDT, L-sTDE: segnav agents lists them) on ObjectGoal / ObjectNav / PointGoal episodes, streaming "
      "one environment live; SegDT's predicted goal mask and, with a segmenter, the single-frame baseline's stream next to "
      "the ground truth with their IoU.";
  kind.fields = {
      {"agent", "enum", "spf", agent_field_description(), {}, {}, discrete_agents()},
      {"checkpoint", "string", "models/checkpoints/goalreacher.pt",
       "the learned agent's checkpoint on the server (GoalReacher, SegDT: models/checkpoints/segdt.pt, L-sTDE)", {}, {},
       {}},
      {"segmenter", "string", "", "segmenter checkpoint on the server: streams its goal mask (baseline) and IoU", {}, {}, {}},
      {"goal_masks", "enum", "ground_truth",
       "goal masks the agent sees: ground truth, or predicted (SegDT: its own; GoalReacher: the segmenter's)", {}, {},
       {"ground_truth", "predicted"}},
      {"task", "enum", "objectgoal", "task", {}, {}, {"objectgoal", "objectnav", "pointgoal"}},
      {"width", "integer", 0, "observation width, pixels (0: a learned agent's checkpoint camera, else 128)", 0, 512, {},
       camera_side},
      {"height", "integer", 0, "observation height, pixels (0: a learned agent's checkpoint camera, else 128)", 0, 512,
       {}, camera_side},
      {"envs", "integer", 4, "environments (scenes) run side by side", 1, 64, {}},
      {"threads", "integer", 2, "worker threads", 1, 64, {}},
      {"stream_fps", "number", 10.0, "live frames per second (0: no frames)", 0, 60, {}},
      {"steps_per_s", "number", 30.0, "pace of the environment steps for watching (0: as fast as possible)", 0, 100000, {}},
      {"seed", "integer", 0, "seed of episode generation and the agent", 0, 1000000000, {}},
      {"trajectory_cap", "integer", 200,
       "finished episodes whose trajectories are kept for replay (the newest; older ones are dropped; 0: none)", 0,
       100000, {}},
      {"again", "string", "",
       "evaluate a checkpoint on test-split scenes again, for this reason (recorded in its test ledger); without "
       "it a second test evaluation is refused", {}, {}, {}},
      {"record_videos", "integer", 0,
       "write videos of the first N episodes as they finish (rgb, goal mask, stored predicted masks, map), listed on "
       "the job page", 0, 1000, {}},
      {"streams", "string", "",
       "more image sensors to stream live, by name, comma-separated: semantic, instance, normal (rgb, depth, the goal "
       "mask and the map always stream)", {}, {}, {},
       [](const nlohmann::json& v) { FrameComposer::sensor_streams_from(v.get<std::string>()); }},
  };
  for (auto& f : agent_option_fields()) kind.fields.push_back(std::move(f));
  add_episode_source_fields(kind.fields);
  for (auto& f : kind.fields)
    if (f.name == "checkpoint") f.shown_when = {"agent", learned_agents()};
  kind.complete = complete_eval_config;
  kind.run = run_eval;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
