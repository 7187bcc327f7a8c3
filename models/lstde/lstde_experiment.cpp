#include "models/lstde/lstde_experiment.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "models/lstde/lstde_agent.h"
#include "models/lstde/lstde_config.h"
#include "models/rl/trainer.h"
#include "sims/core/check.h"
#include "sims/core/marked_section.h"
#include "sims/env/evaluation.h"
#include "sims/task/intervals.h"
#include "sims/task/metrics.h"

namespace segnav::models::lstde {
namespace {

struct Split {
  std::string name;  // "val" | "val-atypical"
  std::string source;
  std::vector<sim::task::Episode> episodes;
};

// One evaluation: per-episode success, SPL and DTS, with the layout gap the agent saw.
struct Run {
  std::vector<double> success, spl, dts;
  std::vector<std::string> scenes, ids;
  double mean_gap = 0, stde_active = 0, seconds = 0;

  double mean(const std::vector<double>& v) const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / static_cast<double>(v.size());
  }
  nlohmann::json to_json() const {
    return {{"sr", mean(success)},          {"spl", mean(spl)},         {"dts", mean(dts)},
            {"episodes", success.size()},   {"mean_layout_gap", mean_gap}, {"stde_active_fraction", stde_active},
            {"seconds", seconds}};
  }
};

Run evaluate_run(sim::env::Agent& agent, const sim::env::EvaluationConfig& config, const Split& split) {
  Run run;
  const auto result = sim::env::evaluate(config, split.episodes, agent);
  for (const auto& o : result.outcomes) {
    const auto m = sim::task::compute_metrics(o, config.task.success_distance);
    run.success.push_back(m.success);
    run.spl.push_back(m.spl);
    run.dts.push_back(m.dts);
    run.scenes.push_back(o.scene_id);
    run.ids.push_back(o.scene_id + "/" + o.episode_id);
  }
  run.seconds = result.seconds;
  if (auto* l = dynamic_cast<LstdeAgent*>(&agent)) {
    run.mean_gap = l->mean_gap();
    run.stde_active = static_cast<double>(l->stde_active_steps()) / std::max(1LL, l->steps());
  }
  return run;
}

// Mean and sample standard deviation over seeds of one metric.
std::string mean_std(const std::vector<const Run*>& runs, std::vector<double> Run::*metric) {
  if (runs.empty()) return "—";
  std::vector<double> v;
  for (const auto* r : runs) v.push_back(r->mean(r->*metric));
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  char s[48];
  if (v.size() < 2) {
    std::snprintf(s, sizeof s, "%.3f", m);
    return s;
  }
  double var = 0;
  for (double x : v) var += (x - m) * (x - m);
  std::snprintf(s, sizeof s, "%.3f ± %.3f", m, std::sqrt(var / static_cast<double>(v.size() - 1)));
  return s;
}

// Per-episode b - a (matched by episode) with a 95 % interval, clustered by scene.
nlohmann::json paired(const Run& a, const Run& b, std::vector<double> Run::*metric) {
  std::map<std::string, double> of_a;
  for (std::size_t i = 0; i < a.ids.size(); ++i) of_a[a.ids[i]] = (a.*metric)[i];
  std::vector<double> d(b.ids.size(), 0.0);
  std::vector<char> measured(b.ids.size(), 0);
  for (std::size_t i = 0; i < b.ids.size(); ++i) {
    const auto it = of_a.find(b.ids[i]);
    if (it == of_a.end()) continue;
    d[i] = (b.*metric)[i] - it->second;
    measured[i] = 1;
  }
  return sim::task::bootstrap_mean(d, measured, b.scenes);
}

std::string signed_cell(const nlohmann::json& m) { return sim::task::interval_cell(m, true); }

// The exploring oracle as `checkpoint` was taught by it (its train.teacher_stop_distance).
std::unique_ptr<sim::env::Agent> teacher_of(const std::string& checkpoint) {
  const auto config = LstdeConfig::from_json(rl::checkpoint_config(checkpoint, "lstde", {}, false));
  return std::make_unique<sim::env::ShortestPathAgent>(true, config.train.teacher_stop_distance);
}

}  // namespace

LstdeExperimentResult run_lstde_experiment(const LstdeExperimentRequest& r,
                                           const std::function<void(const std::string&)>& progress) {
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  SEGNAV_CHECK(!r.setting_i.empty() || !r.setting_iii.empty(),
               "experiment lstde: give setting I and/or setting III checkpoints");
  SEGNAV_CHECK(r.setting_ii.empty() || r.setting_ii.size() == r.setting_i.size(),
               "experiment lstde: setting II needs one counterfactual model per setting I fact model (" +
                   std::to_string(r.setting_i.size()) + "), not " + std::to_string(r.setting_ii.size()));
  sim::env::EvaluationConfig config;
  config.task = LstdeConfig::default_task();
  config.envs = r.envs;
  config.threads = r.threads;
  std::vector<Split> splits;
  for (const auto& [name, file] : {std::pair<std::string, std::string>{"val", r.episodes_typical},
                                   {"val-atypical", r.episodes_atypical}}) {
    Split split{name, file, {}};
    if (file.empty()) {
      say("generating " + std::to_string(r.episodes) + " ObjectNav episodes on " + name);
      split.episodes = sim::env::generate_dataset(config.task, {name, r.episodes, 0, r.threads, true}).episodes;
      split.source = std::to_string(split.episodes.size()) + " episodes generated on " + name + " (seed 0, balanced)";
    } else {
      split.episodes = sim::task::read_episodes(file).episodes;
      split.source = file;
    }
    SEGNAV_CHECK(!split.episodes.empty(), "experiment lstde: no episodes for " + name);
    splits.push_back(std::move(split));
  }

  struct Setting {
    std::string name;
    std::vector<std::string> fact, counterfactual;
  };
  std::vector<Setting> settings;
  if (!r.setting_i.empty()) settings.push_back({"I", r.setting_i, {}});
  if (!r.setting_ii.empty()) settings.push_back({"II", r.setting_i, r.setting_ii});
  if (!r.setting_iii.empty()) settings.push_back({"III", r.setting_iii, {}});

  nlohmann::json json{{"epsilon", r.epsilon}, {"splits", nlohmann::json::array()}};
  std::ostringstream md;
  md << "Produced by `segnav experiment lstde`: ObjectNav (500 steps, success within 1 m with the goal in view), "
        "ground-truth detections, epsilon "
     << r.epsilon << ". Cells: mean ± std over the training seeds given (one value: one seed). "
     << "sTDE − a: per episode, first seed, 95 % interval (bootstrap over scenes).\n\n";
  for (const auto& split : splits) {
    nlohmann::json sj{{"split", split.name}, {"source", split.source}, {"rows", nlohmann::json::array()}};
    say(split.name + ": random, the shortest-path follower and the exploring oracle");
    std::vector<std::pair<std::string, Run>> baselines;
    for (const auto& [name, label] : {std::pair<std::string, std::string>{"random", "random"},
                                      {"spf", "shortest-path follower"},
                                      {"explorer", "exploring oracle (the teacher)"}}) {
      auto agent = name == "explorer" ? teacher_of(settings.front().fact.front()) : sim::env::make_baseline_agent(name, 1);
      baselines.push_back({label, evaluate_run(*agent, config, split)});
    }
    md << "**Table 1, " << split.name << "** (" << split.source << ").\n\n"
       << "| setting | do | a SR | a SPL | a DTS | ā SR | ā SPL | ā DTS | sTDE SR | sTDE SPL | sTDE DTS | "
          "sTDE − a SR | sTDE − a SPL | mean D |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    auto row_of = [&](const std::string& name, const Run& run) {
      md << "| " << name << " | — | " << mean_std({&run}, &Run::success) << " | " << mean_std({&run}, &Run::spl) << " | "
         << mean_std({&run}, &Run::dts) << " | | | | | | | | | |\n";
      sj["rows"].push_back({{"name", name}, {"a", run.to_json()}});
    };
    for (const auto& [label, run] : baselines) row_of(label, run);
    // The fact runs of a checkpoint do not depend on do: evaluated once, shared by both rows and
    // by settings I and II.
    std::map<std::string, Run> fact_runs;
    auto fact_run = [&](const std::string& ckpt) -> const Run& {
      auto it = fact_runs.find(ckpt);
      if (it != fact_runs.end()) return it->second;
      say(split.name + ": " + ckpt + " navigating with a");
      LstdeAgentOptions o;
      o.device = r.device;
      auto agent = load_lstde_agent(ckpt, o);
      return fact_runs[ckpt] = evaluate_run(*agent, config, split);
    };
    // sTDE with do zero and no separate pi-bar, by checkpoint and epsilon: Table 1's row and the
    // sweep's entry at the same epsilon are one evaluation.
    std::map<std::pair<std::string, double>, Run> stde_runs;
    auto stde_run = [&](const std::string& ckpt, double eps) -> const Run& {
      auto it = stde_runs.find({ckpt, eps});
      if (it != stde_runs.end()) return it->second;
      say(split.name + ": " + ckpt + " navigating with stde, do zero, epsilon " + std::to_string(eps));
      LstdeAgentOptions o;
      o.navigate = Navigate::kStde;
      o.epsilon = eps;
      o.device = r.device;
      auto agent = load_lstde_agent(ckpt, o);
      return stde_runs[{ckpt, eps}] = evaluate_run(*agent, config, split);
    };
    for (const auto& s : settings) {
      for (auto how : {Intervention::kZero, Intervention::kRandom}) {
        std::vector<Run> abar, stde;
        std::vector<const Run*> fact;
        for (std::size_t k = 0; k < s.fact.size(); ++k) {
          fact.push_back(&fact_run(s.fact[k]));
          for (auto nav : {Navigate::kCounterfactual, Navigate::kStde}) {
            if (nav == Navigate::kStde && how == Intervention::kZero && s.counterfactual.empty()) {
              stde.push_back(stde_run(s.fact[k], r.epsilon));
              continue;
            }
            say(split.name + ": setting " + s.name + ", do " + intervention_name(how) + ", " + s.fact[k] +
                " navigating with " + navigate_name(nav));
            LstdeAgentOptions o;
            o.navigate = nav;
            o.intervention = how;
            o.epsilon = r.epsilon;
            o.device = r.device;
            if (!s.counterfactual.empty()) o.counterfactual_checkpoint = s.counterfactual[k];
            auto agent = load_lstde_agent(s.fact[k], o);
            (nav == Navigate::kStde ? stde : abar).push_back(evaluate_run(*agent, config, split));
          }
        }
        auto ptrs = [](const std::vector<Run>& v) {
          std::vector<const Run*> p;
          for (const auto& x : v) p.push_back(&x);
          return p;
        };
        const auto dsr = paired(*fact[0], stde[0], &Run::success), dspl = paired(*fact[0], stde[0], &Run::spl);
        char gap[32];
        std::snprintf(gap, sizeof gap, "%.2f", stde[0].mean_gap);
        md << "| " << s.name << " | " << intervention_name(how) << " | " << mean_std(fact, &Run::success) << " | "
           << mean_std(fact, &Run::spl) << " | " << mean_std(fact, &Run::dts) << " | "
           << mean_std(ptrs(abar), &Run::success) << " | " << mean_std(ptrs(abar), &Run::spl) << " | "
           << mean_std(ptrs(abar), &Run::dts) << " | " << mean_std(ptrs(stde), &Run::success) << " | "
           << mean_std(ptrs(stde), &Run::spl) << " | " << mean_std(ptrs(stde), &Run::dts) << " | " << signed_cell(dsr)
           << " | " << signed_cell(dspl) << " | " << gap << " |\n";
        nlohmann::json row{{"setting", s.name}, {"do", intervention_name(how)}, {"fact", s.fact},
                           {"counterfactual", s.counterfactual}, {"stde_minus_a", {{"sr", dsr}, {"spl", dspl}}}};
        for (std::size_t k = 0; k < s.fact.size(); ++k) {
          row["seeds"].push_back({{"a", fact[k]->to_json()}, {"abar", abar[k].to_json()}, {"stde", stde[k].to_json()}});
        }
        sj["rows"].push_back(row);
      }
    }
    md << "\n";
    // The epsilon sweep: setting III (else I), do zero, first seed.
    const auto& sweep_ckpt = !r.setting_iii.empty() ? r.setting_iii.front() : r.setting_i.front();
    md << "**epsilon sweep, " << split.name << "** (setting " << (!r.setting_iii.empty() ? "III" : "I")
       << ", do zero, `" << sweep_ckpt << "`; a: " << mean_std({&fact_run(sweep_ckpt)}, &Run::success) << " SR).\n\n"
       << "| epsilon | SR | SPL | DTS | sTDE − a SR | steps with sTDE active |\n|---|---|---|---|---|---|\n";
    for (double eps : r.epsilons) {
      const auto& run = stde_run(sweep_ckpt, eps);
      const auto d = paired(fact_run(sweep_ckpt), run, &Run::success);
      char active[32];
      std::snprintf(active, sizeof active, "%.3f", run.stde_active);
      md << "| " << eps << " | " << mean_std({&run}, &Run::success) << " | " << mean_std({&run}, &Run::spl) << " | "
         << mean_std({&run}, &Run::dts) << " | " << signed_cell(d) << " | " << active << " |\n";
      sj["epsilon_sweep"].push_back({{"epsilon", eps}, {"stde", run.to_json()}, {"stde_minus_a_sr", d}});
    }
    md << "\n";
    json["splits"].push_back(sj);
  }
  return {json, md.str()};
}

void write_lstde_into_readme(const std::string& path, const std::string& markdown) {
  replace_marked_section(path, "experiment lstde", markdown);
}

}  // namespace segnav::models::lstde
