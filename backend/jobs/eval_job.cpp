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
#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/job_request.h"
#include "backend/media/episode_video.h"
#include "backend/media/mask_runs.h"
#include "backend/media/stored_episode.h"
#include "models/agents/agent_registry.h"
#include "models/core/checkpoint.h"
#include "models/core/test_ledger.h"
#include "models/core/torch_runtime.h"
#include "models/lstde/lstde_agent.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/segdt/segdt_agent.h"
#include "sims/core/text.h"
#include "sims/env/evaluation.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

// The eval job's own fields; the chosen agent's options follow them (agent_option_fields).
struct EvalJobRequest {
  std::string agent = "spf", checkpoint = "models/checkpoints/goalreacher.pt", segmenter, goal_masks = "ground_truth",
              task = "objectgoal";
  EpisodeSource source;
  int width = 0, height = 0, envs = 4, threads = 2;
  double stream_fps = 10.0, steps_per_s = 30.0;
  int seed = 0, trajectory_cap = 200;
  std::string again;
  int record_videos = 0;
  std::string streams;
};

const FieldTable<EvalJobRequest>& eval_table();  // the fields' table, with their help and ranges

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
      models::read_checkpoint_meta(checkpoint, entry.checkpoint_model);
    } catch (const Error& e) {
      refuse("checkpoint", e.what());
    }
    trained = models::checkpoint_task(checkpoint);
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

// One eval job's run: the agent as the registry builds it (and the segmenter beside it), the live
// stream of one environment, each episode's metrics, trajectory and video, and the test ledger.
class EvalRun {
 public:
  explicit EvalRun(JobContext& job);
  int run();

 private:
  void build_agent();
  void record(sim::env::SimulatorAccess& envs, const std::vector<sim::nav::Action>& actions);
  void write_video(const nlohmann::json& trajectory, int number);
  void stream(sim::env::SimulatorAccess& envs, const std::vector<sim::nav::Action>& actions);
  void finish_episode(const sim::task::EpisodeOutcome& o);
  bool step(sim::env::VectorEnv& envs);
  void record_in_test_ledger(const sim::env::EvaluationResult& result, const nlohmann::json& summary);

  JobContext& job_;
  const nlohmann::json& c_;  // the agent's options and inputs are read from it by key
  const EvalJobRequest r_;
  const sim::task::TaskConfig task_;
  const sim::task::EpisodeDataset dataset_;
  sim::env::EvaluationConfig ec_;
  const models::agents::AgentInputs inputs_;
  const nlohmann::json options_;
  std::vector<std::string> tested_;  // the checkpoints this run evaluates on test scenes

  std::unique_ptr<sim::env::Agent> agent_;
  models::segdt::SegDTAgent* segdt_ = nullptr;
  models::lstde::LstdeAgent* lstde_ = nullptr;
  bool segdt_predicts_ = false;  // SegDT on its own masks: predicted_mask streams
  // The single-frame segmenter labels every frame: the agent's input (the registry's wrapper when
  // the agent acts on its masks) or the baseline beside it.
  models::seg::PredictedMaskAgent* baseline_ = nullptr;

  const double stream_fps_, steps_per_s_;
  const std::vector<std::string> sensor_streams_;
  std::vector<sim::env::SensorSpec> stream_specs_;
  std::unique_ptr<FrameComposer> composer_;
  Clock::time_point start_, next_frame_;
  long long vector_steps_ = 0, env_steps_ = 0;
  std::vector<sim::task::EpisodeOutcome> outcomes_;

  // Every episode's camera poses and actions, step by step, for replay (store::Store::add_trajectory).
  const int trajectory_cap_, record_videos_;
  std::map<std::pair<std::string, std::string>, nlohmann::json> recording_;
  // The first record_videos episodes' videos, written as they finish into DATA/videos/<job id>/.
  int videos_written_ = 0;
  std::unique_ptr<media::ReplayRenderer> video_renderer_;
};

EvalRun::EvalRun(JobContext& job)
    : job_(job),
      c_(job.config()),
      r_(read_job_request(eval_table(), c_, job.data_dir())),
      task_(job_task_config(c_)),
      dataset_(job_episodes(job, task_)),
      inputs_(agent_inputs(c_)),
      options_(agent_options(c_)),
      stream_fps_(r_.stream_fps),
      steps_per_s_(r_.steps_per_s),
      sensor_streams_(FrameComposer::sensor_streams_from(r_.streams)),
      trajectory_cap_(r_.trajectory_cap),
      record_videos_(r_.record_videos) {
  ec_.task = task_;
  ec_.scenes = job_scene_search(job);
  ec_.envs = r_.envs;
  ec_.threads = r_.threads;
  ec_.seed = static_cast<std::uint64_t>(r_.seed);
  // The test ledger (models/core/test_ledger.h): a learned agent's checkpoints (and setting II's
  // counterfactual) on test scenes.
  if (models::touches_test_split(dataset_.episodes))
    tested_ = models::agents::evaluated_checkpoints(r_.agent, options_, inputs_);
  models::check_test_evaluation(tested_, r_.again, "again");
  build_agent();
  stream_specs_ = sim::env::resolve_sensors(ec_.task, sensor_streams_);
  composer_ = std::make_unique<FrameComposer>(80, stream_specs_);
  if (auto* t = job.telemetry())
    for (const auto& s : sensor_streams_) t->offer_image(s);
}

void EvalRun::build_agent() {
  const auto& entry = models::agents::builtin_agents().get(r_.agent);
  if (entry.camera_from_checkpoint && !inputs_.checkpoint.empty()) {
    const auto trained = models::checkpoint_task(inputs_.checkpoint);
    for (const char* key : {"width", "height"})
      SEGNAV_CHECK(!trained.contains(key) || trained[key].get<int>() == c_[key].get<int>(),
                   std::string(key) + " " + std::to_string(c_[key].get<int>()) + " differs from the camera " +
                       inputs_.checkpoint + " was trained with (" + key + " " + std::to_string(trained.value(key, 0)) +
                       "); set the job's width and height to the checkpoint's");
  }
  if (entry.learned() || !inputs_.segmenter.empty()) models::configure_torch(ec_.threads);
  auto built = models::agents::build_agent(entry.name, options_, inputs_, ec_.task, config_field);
  job_.log(built.description + " (agent " + built.label + ")");
  agent_ = std::move(built.agent);
  segdt_ = built.segdt;
  lstde_ = built.lstde;
  segdt_predicts_ = segdt_ && inputs_.masks == models::agents::MaskSource::kOwn;
  baseline_ = built.predicted;
  if (!inputs_.segmenter.empty() && !baseline_) {
    ec_.task.rgb = true;
    auto segmenter = models::seg::Segmenter::load(inputs_.segmenter);
    job_.log("segmenter " + inputs_.segmenter + " (" + std::to_string(segmenter->config().model.resolution) + " px)");
    auto wrapped = std::make_unique<models::seg::PredictedMaskAgent>(std::move(agent_), segmenter, false);
    baseline_ = wrapped.get();
    agent_ = std::move(wrapped);
  }
}

void EvalRun::record(sim::env::SimulatorAccess& envs, const std::vector<sim::nav::Action>& actions) {
  if (trajectory_cap_ <= 0 && record_videos_ <= 0) return;
  for (int i = 0; i < envs.size(); ++i) {
    auto& env = envs.env(i);
    if (env.idle()) continue;
    const auto& e = env.episode();
    auto& t = recording_[{e.scene_id, e.episode_id}];
    if (t.is_null())
      t = {{"scene_id", e.scene_id}, {"episode_id", e.episode_id}, {"goal_category", e.object_category},
           {"poses", nlohmann::json::array()}, {"actions", nlohmann::json::array()}};
    const auto pose = env.camera_pose();
    const auto k = static_cast<std::size_t>(i);
    t["poses"].push_back({pose.position.x(), pose.position.y(), pose.position.z(), pose.yaw, pose.pitch});
    t["actions"].push_back(k < actions.size() ? static_cast<int>(actions[k]) : -1);
    // The predicted masks themselves, as run lengths, so that a video shows them (media/episode_video.h).
    if (segdt_predicts_) {
      t["predicted_iou"].push_back(segdt_->last_goal_iou()[k]);
      t["predicted_mask"].push_back(media::mask_to_runs(goal_mask_of(segdt_->last_prediction(), i, env)));
    }
    if (baseline_) {
      t["baseline_iou"].push_back(baseline_->last_goal_iou()[k]);
      t["baseline_mask"].push_back(media::mask_to_runs(goal_mask_of(baseline_->last_prediction(), i, env)));
    }
    if (lstde_) t["layout_gap"].push_back(lstde_->layout()[k].gap);
  }
}

void EvalRun::write_video(const nlohmann::json& trajectory, int number) {
  if (!video_renderer_) video_renderer_ = std::make_unique<media::ReplayRenderer>(job_.data_dir());
  const std::string scene = trajectory["scene_id"], episode = trajectory["episode_id"];
  const std::string name = media::episode_video_name(scene, episode, "mp4");
  const auto path = std::filesystem::path(media::job_video_dir(job_.data_dir(), job_.job_id())) / name;
  const int frames = media::write_episode_video(*video_renderer_, job_.config(), trajectory, path.string(), {});
  job_.metric("video", number, {{"file", name}, {"frames", frames}, {"scene_id", scene}, {"episode_id", episode},
                                {"url", "/api/jobs/" + std::to_string(job_.job_id()) + "/videos/" + name}});
}

// After each act: record every environment, and stream the first busy one (DDS every step; the
// page's frame at stream_fps).
void EvalRun::stream(sim::env::SimulatorAccess& envs, const std::vector<sim::nav::Action>& actions) {
  record(envs, actions);
  int shown = -1;
  for (int i = 0; i < envs.size() && shown < 0; ++i)
    if (!envs.env(i).idle()) shown = i;
  if (shown < 0) return;
  const auto k = static_cast<std::size_t>(shown);
  auto& env = envs.env(shown);
  const auto predicted = segdt_predicts_ ? goal_mask_of(segdt_->last_prediction(), shown, env) : std::vector<std::uint8_t>{};
  publish_live(job_, env, predicted, stream_specs_);
  const auto now = Clock::now();
  const bool frame_due = stream_fps_ > 0 && now >= next_frame_;
  if (lstde_) publish_layout(job_, env_steps_, shown, env, lstde_->layout()[k], frame_due);
  if (!frame_due) return;
  if (lstde_) composer_->set_map_marks(expected_goal_places(env, lstde_->layout()[k].goal_row));
  next_frame_ = now + std::chrono::microseconds(static_cast<long long>(1e6 / stream_fps_));
  nlohmann::json step = {{"env", shown}, {"distance", env.distance_to_goal()}, {"goal_fraction", env.goal_fraction()}};
  StreamedMask shown_predicted, shown_baseline;
  if (segdt_predicts_) {
    shown_predicted = {&predicted, segdt_->last_goal_iou()[k]};
    if (shown_predicted.iou >= 0) step["predicted_iou"] = shown_predicted.iou;
  }
  const auto baseline_mask = baseline_ ? goal_mask_of(baseline_->last_prediction(), shown, env) : std::vector<std::uint8_t>{};
  if (baseline_ && !baseline_mask.empty()) {
    shown_baseline = {&baseline_mask, baseline_->last_goal_iou()[k]};
    if (shown_baseline.iou >= 0) step["goal_iou"] = shown_baseline.iou;
  }
  composer_->stream(job_, env, shown_predicted, shown_baseline);
  job_.metric("step", env_steps_, step);
}

void EvalRun::finish_episode(const sim::task::EpisodeOutcome& o) {
  outcomes_.push_back(o);
  const auto m = sim::task::compute_metrics(o, task_.success_distance);
  auto episode = sim::task::to_json(o, m);
  const double predicted_iou = segdt_predicts_ ? segdt_->episode_iou().iou(o.scene_id, o.episode_id) : -1;
  const double baseline_iou = baseline_ ? baseline_->episode_iou().iou(o.scene_id, o.episode_id) : -1;
  if (predicted_iou >= 0) episode["predicted_iou"] = predicted_iou;
  if (baseline_iou >= 0) episode["baseline_iou"] = baseline_iou;
  job_.metric("episode", env_steps_, episode);
  if (const auto it = recording_.find({o.scene_id, o.episode_id}); it != recording_.end()) {
    it->second["success"] = o.success;
    it->second["spl"] = m.spl;
    if (videos_written_ < record_videos_) write_video(it->second, ++videos_written_);
    if (trajectory_cap_ > 0) job_.trajectory(o.scene_id, o.episode_id, it->second, trajectory_cap_);
    recording_.erase(it);
  }
  const auto summary = sim::task::summarise(outcomes_, task_.success_distance);
  auto values = sim::task::to_json(summary)["overall"];
  values["steps_per_s"] = env_steps_ / std::max(1e-6, std::chrono::duration<double>(Clock::now() - start_).count());
  values["episodes_total"] = dataset_.episodes.size();
  if (baseline_) values["goal_mask_iou"] = baseline_->mean_goal_iou();
  if (segdt_predicts_) values["predicted_mask_iou"] = segdt_->mean_goal_iou();
  if (lstde_) values["mean_layout_gap"] = lstde_->mean_gap();
  job_.metric("summary", env_steps_, values);
  if (auto* t = job_.telemetry())
    t->episode({o.episode_id, o.scene_id, o.goal_category, o.success, m.spl, m.soft_spl, m.dts, o.steps, m.path_length,
                o.collisions, predicted_iou, baseline_iou});
}

bool EvalRun::step(sim::env::VectorEnv& envs) {
  ++vector_steps_;
  for (int i = 0; i < envs.size(); ++i) env_steps_ += !envs.env(i).idle();
  if (steps_per_s_ > 0)
    std::this_thread::sleep_until(start_ + std::chrono::microseconds(static_cast<long long>(vector_steps_ * 1e6 / steps_per_s_)));
  return !job_.stop_requested();
}

// A run that looked at test is recorded, a stopped one as stopped.
void EvalRun::record_in_test_ledger(const sim::env::EvaluationResult& result, const nlohmann::json& summary) {
  nlohmann::json described = c_;
  for (const char* key : {"dds", "dds_domain", "dds_linger_s", "dds_wait_s", "stream_fps", "steps_per_s", "trajectory_cap"})
    described.erase(key);
  auto recorded = models::evaluation_record(summary, result.outcomes.size());
  recorded["stopped"] = job_.stop_requested();
  models::record_test_evaluation(tested_, "eval job " + std::to_string(job_.job_id()) + " " + described.dump(),
                                 cli::source_commit(), recorded, r_.again);
  job_.log("recorded in the test ledger (" + models::test_ledger_file(tested_.front()) + ")");
}

int EvalRun::run() {
  AfterActAgent streaming(
      *agent_,
      [this](sim::env::SimulatorAccess& envs, const std::vector<sim::nav::Action>& actions) { stream(envs, actions); },
      sensor_streams_, sim::env::default_sensors(ec_.task));
  sim::env::EvaluationHooks hooks;
  hooks.on_episode = [this](const sim::task::EpisodeOutcome& o) { finish_episode(o); };
  hooks.on_step = [this](sim::env::VectorEnv& envs) { return step(envs); };
  start_ = next_frame_ = Clock::now();
  const auto result = sim::env::evaluate(ec_, dataset_.episodes, streaming, hooks);
  auto final_summary = result.to_json(task_.success_distance);
  final_summary.erase("episodes");
  if (!tested_.empty()) record_in_test_ledger(result, final_summary);
  job_.log("evaluated " + std::to_string(result.outcomes.size()) + " episodes: " + final_summary["overall"].dump());
  return 0;
}

int run_eval(JobContext& job) { return EvalRun(job).run(); }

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
      FieldSpec f = fields_from_schema(nlohmann::json::array({option})).front();
      f.description = joined(takers, ", ") + ": " + f.description;
      f.shown_when = {"agent", takers};
      fields.push_back(std::move(f));
    }
  return fields;
}

const FieldTable<EvalJobRequest>& eval_table() {
  using R = EvalJobRequest;
  static const std::string agent_help = agent_field_description();
  static const auto t = [] {
    FieldTable<R> t;
    t.choice("agent", &R::agent, discrete_agents(), agent_help.c_str())
        .add("checkpoint", &R::checkpoint,
             "the learned agent's checkpoint on the server (GoalReacher, SegDT: models/checkpoints/segdt.pt, L-sTDE)")
        .path("server")
        .add("segmenter", &R::segmenter, "segmenter checkpoint on the server: streams its goal mask (baseline) and IoU")
        .path("server")
        .choice("goal_masks", &R::goal_masks, {"ground_truth", "predicted"},
                "goal masks the agent sees: ground truth, or predicted (SegDT: its own; GoalReacher: the segmenter's)")
        .choice("task", &R::task, {"objectgoal", "objectnav", "pointgoal"}, "task");
    add_episode_source(t, &R::source)
        .add("width", &R::width, "observation width, pixels (0: a learned agent's checkpoint camera, else 128)", {0, 512})
        .add("height", &R::height, "observation height, pixels (0: a learned agent's checkpoint camera, else 128)", {0, 512})
        .add("envs", &R::envs, "environments (scenes) run side by side", {1, 64})
        .add("threads", &R::threads, "worker threads", {1, 64})
        .add("stream_fps", &R::stream_fps, "live frames per second (0: no frames)", {0, 60})
        .add("steps_per_s", &R::steps_per_s, "pace of the environment steps for watching (0: as fast as possible)",
             {0, 100000})
        .add("seed", &R::seed, "seed of episode generation and the agent", {0, 1000000000})
        .add("trajectory_cap", &R::trajectory_cap,
             "finished episodes whose trajectories are kept for replay (the newest; older ones are dropped; 0: none)",
             {0, 100000})
        .add("again", &R::again,
             "evaluate a checkpoint on test-split scenes again, for this reason (recorded in its test ledger); without "
             "it a second test evaluation is refused")
        .add("record_videos", &R::record_videos,
             "write videos of the first N episodes as they finish (rgb, goal mask, stored predicted masks, map), listed "
             "on the job page",
             {0, 1000})
        .add("streams", &R::streams,
             "more image sensors to stream live, by name, comma-separated: semantic, instance, normal (rgb, depth, the "
             "goal mask and the map always stream)");
    return t;
  }();
  return t;
}

}  // namespace

void register_eval_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "eval";
  kind.description =
      "Evaluate an agent (an oracle, random, GoalReacher, SegDT, L-sTDE: segnav agents lists them) on ObjectGoal / ObjectNav / PointGoal episodes, streaming "
      "one environment live; SegDT's predicted goal mask and, with a segmenter, the single-frame baseline's stream next to "
      "the ground truth with their IoU.";
  kind.fields = job_fields(eval_table());
  for (const char* side : {"width", "height"})
    field_named(kind.fields, side).check = [](const nlohmann::json& v) {
      SEGNAV_CHECK(v.get<int>() == 0 || v.get<int>() >= 16, "0 (the checkpoint's) or at least 16 pixels");
    };
  field_named(kind.fields, "streams").check = [](const nlohmann::json& v) {
    FrameComposer::sensor_streams_from(v.get<std::string>());
  };
  check_episode_source_fields(kind.fields);
  for (auto& f : agent_option_fields()) kind.fields.push_back(std::move(f));
  field_named(kind.fields, "checkpoint").shown_when = {"agent", learned_agents()};
  kind.complete = complete_eval_config;
  kind.run = run_eval;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
