#include "models/lstde/lstde_experiment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <tuple>

#include "models/agents/agent_registry.h"
#include "models/lstde/lstde_agent.h"
#include "models/lstde/lstde_config.h"
#include "models/lstde/lstde_training.h"
#include "models/rl/trainer.h"
#include "sims/core/check.h"
#include "sims/core/marked_section.h"
#include "sims/env/evaluation.h"
#include "sims/task/intervals.h"
#include "sims/task/metrics.h"

namespace segnav::models::lstde {
namespace {

struct Split {
  std::string key;   // "select" | "val" | "val-atypical" | "misplaced"
  std::string name;  // the scene set, or "<atypical set>, misplaced goals"
  std::string source;
  std::vector<sim::task::Episode> episodes;
};

// One evaluation: per-episode success, SPL and DTS, with the layout gap the agent saw.
struct Run {
  std::vector<double> success, spl, dts;
  std::vector<std::string> scenes, ids, placements;  // placements: goal_placement per episode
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
    run.placements.push_back(o.goal_placement);
  }
  run.seconds = result.seconds;
  if (auto* l = dynamic_cast<LstdeAgent*>(&agent)) {
    run.mean_gap = l->mean_gap();
    run.stde_active = static_cast<double>(l->stde_active_steps()) / std::max(1LL, l->steps());
  }
  return run;
}

std::string fixed3(double x) {
  char s[16];
  std::snprintf(s, sizeof s, "%.3f", x);
  return s;
}

// Mean and sample standard deviation over seeds of one metric.
std::string mean_std(const std::vector<const Run*>& runs, std::vector<double> Run::*metric) {
  if (runs.empty()) return "—";
  std::vector<double> v;
  for (const auto* r : runs) v.push_back(r->mean(r->*metric));
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  if (v.size() < 2) return fixed3(m);
  char s[48];
  double var = 0;
  for (double x : v) var += (x - m) * (x - m);
  std::snprintf(s, sizeof s, "%.3f ± %.3f", m, std::sqrt(var / static_cast<double>(v.size() - 1)));
  return s;
}

// Per-episode b - a (matched by episode) with a 95 % interval, clustered by scene; `placement`
// given: over the episodes whose goal stands so only.
nlohmann::json paired(const Run& a, const Run& b, std::vector<double> Run::*metric, const std::string& placement = "") {
  std::map<std::string, double> of_a;
  for (std::size_t i = 0; i < a.ids.size(); ++i) of_a[a.ids[i]] = (a.*metric)[i];
  std::vector<double> d(b.ids.size(), 0.0);
  std::vector<char> measured(b.ids.size(), 0);
  for (std::size_t i = 0; i < b.ids.size(); ++i) {
    const auto it = of_a.find(b.ids[i]);
    if (it == of_a.end() || (!placement.empty() && b.placements[i] != placement)) continue;
    d[i] = (b.*metric)[i] - it->second;
    measured[i] = 1;
  }
  return sim::task::bootstrap_mean(d, measured, b.scenes);
}

std::string signed_cell(const nlohmann::json& m) { return sim::task::interval_cell(m, true); }

// The mean of a metric over the episodes whose goal stands `placement`, and how many there are.
std::pair<double, int> mean_where(const Run& run, std::vector<double> Run::*metric, const std::string& placement) {
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < run.placements.size(); ++i)
    if (run.placements[i] == placement) sum += (run.*metric)[i], ++n;
  return {n ? sum / n : 0.0, n};
}


// A threshold or weight as a table or log writes it: 2, 0.8.
std::string short_number(double x) {
  char s[16];
  std::snprintf(s, sizeof s, "%g", x);
  return s;
}

// The teacher `checkpoint` was taught by, as it was configured there.
LstdeConfig checkpoint_lstde_config(const std::string& checkpoint) {
  return LstdeConfig::from_json(rl::checkpoint_config(checkpoint, "lstde", {}, false));
}

// The formula a form runs, for the table's caption.
std::string form_formula(StdeForm form) {
  switch (form) {
    case StdeForm::kPaper: return "a − ReLU(D − ε)·ā";
    case StdeForm::kReleased: return "a + s·(a − ā), s = min(ReLU(D − ε), " + short_number(kReleasedMaxWeight) + ")";
    case StdeForm::kLayout:
      return "a − s·(a − a_z̄), a_z̄ the fact model with w uniform, s = min(ReLU(D − ε), " +
             short_number(default_max_weight(form)) + ")";
  }
  return "?";
}

struct Setting {
  std::string name;
  std::vector<std::string> fact, counterfactual;
};

// One `experiment lstde` run: its splits one after the other, each with its own cache of runs.
class LstdeExperiment {
 public:
  LstdeExperiment(const LstdeExperimentRequest& request, const std::function<void(const std::string&)>& progress);
  LstdeExperimentResult run();

 private:
  void say(const std::string& s) const {
    if (progress_) progress_(s);
  }
  void check_request() const;
  std::vector<Split> read_splits() const;
  void write_caption();
  void run_split(const Split& split);
  // Every L-sTDE evaluation of the split, cached by what it runs (a ignores do, epsilon and form;
  // a-bar ignores epsilon and form), so that runs shared by settings, rows, forms and the sweep are
  // evaluated once.
  const Run& run_of(const Split& split, const std::string& ckpt, const std::string& counterfactual, Navigate nav,
                    Intervention how, double eps, StdeForm form);
  const Run& fact_run(const Split& split, const std::string& ckpt) {
    return run_of(split, ckpt, "", Navigate::kFact, Intervention::kZero, 0, StdeForm::kPaper);
  }
  std::vector<std::pair<std::string, Run>> baselines(const Split& split);
  void table_one(const Split& split, nlohmann::json& sj);
  void table_one_row(const Split& split, const Setting& s, Intervention how, StdeForm form, nlohmann::json& sj,
                     ResultTable& table, ResultTable& misplaced);
  void epsilon_sweep(const Split& split, nlohmann::json& sj);
  void choose_epsilons(const Split& split, const nlohmann::json& sj);

  const LstdeExperimentRequest& r_;
  const std::function<void(const std::string&)>& progress_;
  std::vector<StdeForm> table_forms_;
  sim::env::EvaluationConfig config_;
  std::string val_, atypical_, select_;  // the world's scene sets
  std::vector<Setting> settings_;
  bool choose_ = false;  // the selection split chooses each form's epsilon and the reported form
  // Each form's Table 1 threshold: r.epsilon, or the one chosen on the selection split.
  std::map<StdeForm, double> epsilon_of_;
  // The forms Table 1 reports: all asked for, or the one chosen on the selection split.
  std::vector<StdeForm> reported_forms_;
  LstdeConfig taught_;  // the first fact model's teacher, as it was configured
  nlohmann::json json_;
  ResultReport md_;
  using RunKey = std::tuple<std::string, std::string, Navigate, Intervention, double, StdeForm>;
  std::map<RunKey, Run> runs_;  // the current split's
};

LstdeExperiment::LstdeExperiment(const LstdeExperimentRequest& r, const std::function<void(const std::string&)>& progress)
    : r_(r), progress_(progress) {
  check_request();
  for (const auto& f : r.stde_forms) table_forms_.push_back(stde_form_from_name(f));
  const bool houses = r.world == "houses";
  config_.task = LstdeConfig::default_task();
  // A house's goal is reached where the agent can see it from (as in task_objectnav_house.json).
  config_.task.view_points_see_goal = houses;
  if (r.max_steps > 0) config_.task.max_steps = r.max_steps;
  config_.envs = r.envs;
  config_.threads = r.threads;
  val_ = houses ? "val-house" : "val";
  atypical_ = val_ + "-atypical";
  select_ = val_ + "-select";
  if (!r.setting_i.empty()) settings_.push_back({"I", r.setting_i, {}});
  if (!r.setting_ii.empty()) settings_.push_back({"II", r.setting_i, r.setting_ii});
  if (!r.setting_iii.empty()) settings_.push_back({"III", r.setting_iii, {}});
  choose_ = std::find(r.splits.begin(), r.splits.end(), "select") != r.splits.end();
  for (auto form : table_forms_) epsilon_of_[form] = r.epsilon;
  reported_forms_ = table_forms_;
}

void LstdeExperiment::check_request() const {
  SEGNAV_CHECK(!r_.setting_i.empty() || !r_.setting_iii.empty(),
               "experiment lstde: give setting I and/or setting III checkpoints");
  SEGNAV_CHECK(r_.setting_ii.empty() || r_.setting_ii.size() == r_.setting_i.size(),
               "experiment lstde: setting II needs one counterfactual model per setting I fact model (" +
                   std::to_string(r_.setting_i.size()) + "), not " + std::to_string(r_.setting_ii.size()));
  SEGNAV_CHECK(!r_.stde_forms.empty(), "experiment lstde: give at least one sTDE form");
  for (const auto& f : r_.stde_forms) stde_form_from_name(f);
  SEGNAV_CHECK(r_.world == "apartments" || r_.world == "houses",
               "experiment lstde: unknown world '" + r_.world + "': use apartments or houses");
  SEGNAV_CHECK(r_.max_steps >= 0, "experiment lstde: max_steps must be 0 (the task's) or more, not " +
                                      std::to_string(r_.max_steps));
}

std::vector<Split> LstdeExperiment::read_splits() const {
  struct SplitSpec {
    std::string key, name, scenes, placement, file;
  };
  const std::vector<SplitSpec> known = {
      {"select", select_, select_, "", ""},
      {"val", val_, val_, "", r_.episodes_typical},
      {"val-atypical", atypical_, atypical_, "", r_.episodes_atypical},
      {"misplaced", atypical_ + ", misplaced goals", atypical_, "atypical", r_.episodes_misplaced}};
  SEGNAV_CHECK(!r_.splits.empty(), "experiment lstde: give at least one split");
  std::string names;
  for (const auto& k : known) names += (names.empty() ? "" : " | ") + k.key;
  for (const auto& want : r_.splits) {
    SEGNAV_CHECK(std::any_of(known.begin(), known.end(), [&](const SplitSpec& k) { return k.key == want; }),
                 "experiment lstde: unknown split '" + want + "' (" + names + ")");
  }
  std::vector<Split> splits;
  for (const auto& [key, name, scenes, placement, file] : known) {
    if (std::find(r_.splits.begin(), r_.splits.end(), key) == r_.splits.end()) continue;
    Split split{key, name, file, {}};
    if (file.empty()) {
      say("generating " + std::to_string(r_.episodes) + " ObjectNav episodes on " + name);
      sim::env::DatasetRequest request;
      request.scenes = scenes;
      request.count = r_.episodes;
      request.threads = r_.threads;
      request.balanced = true;
      request.goal_placement = placement;
      split.episodes = sim::env::generate_dataset(config_.task, request).episodes;
      split.source = std::to_string(split.episodes.size()) + " episodes generated on " + scenes + " (seed 0, balanced" +
                     (placement.empty() ? "" : ", misplaced goals only") + ")";
    } else {
      split.episodes = sim::task::read_episodes(file).episodes;
      split.source = file;
    }
    SEGNAV_CHECK(!split.episodes.empty(), "experiment lstde: no episodes for " + name);
    splits.push_back(std::move(split));
  }
  return splits;
}

void LstdeExperiment::write_caption() {
  const bool layout_form = std::find(table_forms_.begin(), table_forms_.end(), StdeForm::kLayout) != table_forms_.end();
  md_ << "Produced by `segnav experiment lstde`: ObjectNav (" << config_.task.max_steps
      << (r_.max_steps > 0 ? " steps, fewer than the task's 500: a quick check, not a result" : " steps")
      << ", success within 1 m with the goal in view), "
         "ground-truth detections, "
      << (r_.sample ? "actions sampled from the softmax of the logits" : "the most likely action") << ", "
      << (choose_ ? "each form's epsilon, and the form Table 1 reports, chosen on " + select_ +
                        " (its sweep below; no result reports that split)"
                  : "epsilon " + short_number(r_.epsilon))
      << ". sTDE forms: ";
  for (std::size_t i = 0; i < table_forms_.size(); ++i)
    md_ << (i ? "; " : "") << stde_form_name(table_forms_[i]) << ", " << form_formula(table_forms_[i]);
  md_ << ". "
      << (layout_form ? "The layout form does not use ā: its rows show ā under do zero. " : "")
      << "Cells: mean ± std over the training seeds given (one value: one seed). "
      << "sTDE − a: per episode, first seed, 95 % interval (bootstrap over scenes).\n\n";
}

const Run& LstdeExperiment::run_of(const Split& split, const std::string& ckpt, const std::string& counterfactual,
                                   Navigate nav, Intervention how, double eps, StdeForm form) {
  const bool layout_free = runs_layout_free(nav, form);
  if (nav == Navigate::kFact || layout_free) how = Intervention::kZero;
  if (nav != Navigate::kStde) eps = 0, form = StdeForm::kPaper;
  const std::string cf = nav == Navigate::kFact || layout_free ? "" : counterfactual;
  const RunKey key{ckpt, cf, nav, how, eps, form};
  if (auto it = runs_.find(key); it != runs_.end()) return it->second;
  std::string what = ckpt + (cf.empty() ? "" : " with pi-bar " + cf) + " navigating with " + navigate_name(nav);
  if (nav != Navigate::kFact && !layout_free) what += ", do " + std::string(intervention_name(how));
  if (nav == Navigate::kStde) what += ", " + std::string(stde_form_name(form)) + " form, epsilon " + short_number(eps);
  say(split.name + ": " + what);
  agents::AgentInputs in;
  in.checkpoint = ckpt;
  in.device = r_.device;
  in.sample = r_.sample;
  auto task = config_.task;
  auto agent = agents::build_agent("lstde",
                                   {{"navigate", navigate_name(nav)}, {"do", intervention_name(how)}, {"epsilon", eps},
                                    {"stde_form", stde_form_name(form)}, {"counterfactual", cf}},
                                   in, task, [](const std::string& key) { return "--" + key; });
  return runs_[key] = evaluate_run(*agent.agent, config_, split);
}

// The floor and ceiling: random, the shortest-path follower, the (depth-band) exploring oracle,
// and the teacher where it is another one (the layout-guided: the layout-blind floor of the same
// exploration; the frontier explorer of houses).
std::vector<std::pair<std::string, Run>> LstdeExperiment::baselines(const Split& split) {
  const bool other_teacher = taught_.train.teacher == "layout_explorer" || taught_.train.teacher == "frontier_explorer";
  const std::string teacher_label = taught_.train.teacher == "layout_explorer"
                                        ? "layout-guided exploring oracle (the teacher)"
                                        : "frontier-exploring oracle (the teacher)";
  say(split.name + ": random, the shortest-path follower and the exploring oracle" +
      (other_teacher ? std::string(" and the teacher") : std::string()));
  std::vector<std::pair<std::string, Run>> out;
  for (const auto& [name, label] :
       {std::pair<std::string, std::string>{"random", "random"},
        {"spf", "shortest-path follower"},
        {"explorer", other_teacher ? "exploring oracle" : "exploring oracle (the teacher)"},
        {"teacher", teacher_label}}) {
    if (name == "teacher" && !other_teacher) continue;
    // the teacher as trained (its config's cues), the others from the agent registry
    std::unique_ptr<sim::env::Agent> agent;
    auto task = config_.task;
    const nlohmann::json options = name == "explorer" ? nlohmann::json{{"stop_distance", taught_.train.teacher_stop_distance}}
                                                      : nlohmann::json::object();
    if (name == "teacher") agent = make_teacher_agent(taught_, r_.threads);
    else agent = agents::build_agent(name, options, {}, task, [](const std::string& key) { return key; }).agent;
    out.push_back({label, evaluate_run(*agent, config_, split)});
  }
  return out;
}

// One row of Table 1: a, a-bar and sTDE of a setting under one intervention and form; on a split
// that holds misplaced goals and others, its row of the misplaced-goal table too (first seed).
void LstdeExperiment::table_one_row(const Split& split, const Setting& s, Intervention how, StdeForm form,
                                    nlohmann::json& sj, ResultTable& table, ResultTable& misplaced) {
  const std::string how_cell = form == StdeForm::kLayout ? "—" : intervention_name(how);
  std::vector<const Run*> fact, abar, stde;
  for (std::size_t k = 0; k < s.fact.size(); ++k) {
    const auto cf = s.counterfactual.empty() ? std::string() : s.counterfactual[k];
    fact.push_back(&fact_run(split, s.fact[k]));
    abar.push_back(&run_of(split, s.fact[k], cf, Navigate::kCounterfactual, how, 0, StdeForm::kPaper));
    stde.push_back(&run_of(split, s.fact[k], cf, Navigate::kStde, how, epsilon_of_[form], form));
  }
  const auto dsr = paired(*fact[0], *stde[0], &Run::success), dspl = paired(*fact[0], *stde[0], &Run::spl);
  char gap[32];
  std::snprintf(gap, sizeof gap, "%.2f", stde[0]->mean_gap);
  table.add_row(s.name, {how_cell, stde_form_name(form), mean_std(fact, &Run::success), mean_std(fact, &Run::spl),
                         mean_std(fact, &Run::dts), mean_std(abar, &Run::success), mean_std(abar, &Run::spl),
                         mean_std(abar, &Run::dts), mean_std(stde, &Run::success), mean_std(stde, &Run::spl),
                         mean_std(stde, &Run::dts), signed_cell(dsr), signed_cell(dspl), gap});
  nlohmann::json row{{"setting", s.name},      {"do", intervention_name(how)},
                     {"stde_form", stde_form_name(form)}, {"fact", s.fact},
                     {"counterfactual", s.counterfactual}, {"stde_minus_a", {{"sr", dsr}, {"spl", dspl}}}};
  for (std::size_t k = 0; k < s.fact.size(); ++k)
    row["seeds"].push_back({{"a", fact[k]->to_json()}, {"abar", abar[k]->to_json()}, {"stde", stde[k]->to_json()}});
  const auto [a_sr, count] = mean_where(*fact[0], &Run::success, "atypical");
  if (count > 0 && count < static_cast<int>(fact[0]->success.size())) {
    const double abar_sr = mean_where(*abar[0], &Run::success, "atypical").first;
    const double stde_sr = mean_where(*stde[0], &Run::success, "atypical").first;
    const auto msr = paired(*fact[0], *stde[0], &Run::success, "atypical");
    const auto mspl = paired(*fact[0], *stde[0], &Run::spl, "atypical");
    misplaced.add_row(s.name, {how_cell, stde_form_name(form), std::to_string(count), fixed3(a_sr), fixed3(abar_sr),
                               fixed3(stde_sr), signed_cell(msr), signed_cell(mspl)});
    row["misplaced_goals"] = {{"episodes", count},
                              {"a_sr", a_sr},
                              {"abar_sr", abar_sr},
                              {"stde_sr", stde_sr},
                              {"stde_minus_a", {{"sr", msr}, {"spl", mspl}}}};
  }
  sj["rows"].push_back(row);
}

void LstdeExperiment::table_one(const Split& split, nlohmann::json& sj) {
  const auto floor_and_ceiling = baselines(split);
  std::string caption = " (" + split.source;
  if (choose_)
    for (auto form : reported_forms_)
      caption += "; " + std::string(stde_form_name(form)) + " form, epsilon " + short_number(epsilon_of_[form]);
  auto& table = md_.table(make_table("Table 1, " + split.name, caption + ").", "setting",
                                     {"do", "sTDE form", "a SR", "a SPL", "a DTS", "ā SR", "ā SPL", "ā DTS", "sTDE SR",
                                      "sTDE SPL", "sTDE DTS", "sTDE − a SR", "sTDE − a SPL", "mean D"}));
  auto row_of = [&](const std::string& name, const std::vector<const Run*>& seeds) {
    table.add_row(name, {"—", "—", mean_std(seeds, &Run::success), mean_std(seeds, &Run::spl), mean_std(seeds, &Run::dts)});
    nlohmann::json row{{"name", name}, {"a", seeds.front()->to_json()}};
    for (const auto* run : seeds) row["a_seeds"].push_back(run->to_json());
    sj["rows"].push_back(row);
  };
  for (const auto& [label, run] : floor_and_ceiling) row_of(label, {&run});
  // The layout form's sTDE mixes in a_z-bar, not a-bar: one row per fact model (do and pi-bar do
  // not change it), after a row of a_z-bar itself.
  const bool layout_row = std::find(reported_forms_.begin(), reported_forms_.end(), StdeForm::kLayout) != reported_forms_.end();
  for (const auto& s : settings_) {
    if (!layout_row || s.name == "II") continue;
    std::vector<const Run*> free;
    for (const auto& ckpt : s.fact)
      free.push_back(&run_of(split, ckpt, "", Navigate::kLayoutFree, Intervention::kZero, 0, StdeForm::kPaper));
    row_of("setting " + s.name + ": a_z̄ (the fact model, w uniform)", free);
  }
  auto misplaced = make_table("Misplaced goals, " + split.name,
                              ": the episodes whose goal category stands in no room of the kind the generator puts it in "
                              "(a bed outside every bedroom), first seed.",
                              "setting",
                              {"do", "sTDE form", "episodes", "a SR", "ā SR", "sTDE SR", "sTDE − a SR", "sTDE − a SPL"});
  for (auto form : reported_forms_)
    for (const auto& s : settings_) {
      if (form == StdeForm::kLayout && s.name == "II") continue;
      for (auto how : {Intervention::kZero, Intervention::kRandom})
        if (form != StdeForm::kLayout || how == Intervention::kZero)
          table_one_row(split, s, how, form, sj, table, misplaced);
    }
  if (!misplaced.rows.empty()) md_.table(std::move(misplaced));
}

// The epsilon sweep per form: setting III (else I), do zero, first seed.
void LstdeExperiment::epsilon_sweep(const Split& split, nlohmann::json& sj) {
  const auto& sweep_ckpt = !r_.setting_iii.empty() ? r_.setting_iii.front() : r_.setting_i.front();
  auto& table = md_.table(make_table(
      "epsilon sweep, " + split.name + (split.key == "select" ? ", the selection split" : ""),
      " (setting " + std::string(!r_.setting_iii.empty() ? "III" : "I") + ", do zero, `" + sweep_ckpt +
          "`; a: " + mean_std({&fact_run(split, sweep_ckpt)}, &Run::success) + " SR).",
      "form", {"epsilon", "SR", "SPL", "DTS", "sTDE − a SR", "sTDE − a SPL", "steps with sTDE active"}));
  for (auto form : table_forms_) {
    for (double eps : r_.epsilons) {
      const auto& run = run_of(split, sweep_ckpt, "", Navigate::kStde, Intervention::kZero, eps, form);
      const auto d = paired(fact_run(split, sweep_ckpt), run, &Run::success);
      const auto dspl = paired(fact_run(split, sweep_ckpt), run, &Run::spl);
      table.add_row(stde_form_name(form), {short_number(eps), mean_std({&run}, &Run::success), mean_std({&run}, &Run::spl),
                                           mean_std({&run}, &Run::dts), signed_cell(d), signed_cell(dspl),
                                           fixed3(run.stde_active)});
      sj["epsilon_sweep"].push_back({{"form", stde_form_name(form)},
                                     {"epsilon", eps},
                                     {"stde", run.to_json()},
                                     {"stde_minus_a_sr", d},
                                     {"stde_minus_a_spl", dspl}});
    }
  }
}

// Each form's threshold: the highest sTDE SR over the selection split's sweep, the larger epsilon
// on a tie; Table 1 then reports the form whose chosen threshold has the highest SR (the first
// asked for on a tie).
void LstdeExperiment::choose_epsilons(const Split& split, const nlohmann::json& sj) {
  md_ << "Chosen on " << split.name << ":";
  double best_of_forms = -1;
  for (auto form : table_forms_) {
    double best = -1;
    for (const auto& point : sj["epsilon_sweep"]) {
      if (point["form"] != stde_form_name(form)) continue;
      const double sr = point["stde"]["sr"].get<double>(), eps = point["epsilon"].get<double>();
      if (sr > best || (sr == best && eps > epsilon_of_[form])) best = sr, epsilon_of_[form] = eps;
    }
    md_ << " " << stde_form_name(form) << " epsilon " << short_number(epsilon_of_[form]) << " (SR " << fixed3(best) << ");";
    json_["chosen_epsilon"][stde_form_name(form)] = epsilon_of_[form];
    if (best > best_of_forms) best_of_forms = best, reported_forms_ = {form};
  }
  json_["chosen_form"] = stde_form_name(reported_forms_.front());
  md_ << " Table 1 reports the " << stde_form_name(reported_forms_.front()) << " form.\n\n";
}

void LstdeExperiment::run_split(const Split& split) {
  runs_.clear();
  nlohmann::json sj{{"split", split.name}, {"source", split.source}, {"rows", nlohmann::json::array()}};
  if (split.key != "select") table_one(split, sj);
  if (!choose_ || split.key == "select") {
    epsilon_sweep(split, sj);
    if (split.key == "select") choose_epsilons(split, sj);
  }
  json_["splits"].push_back(sj);
}

LstdeExperimentResult LstdeExperiment::run() {
  const auto splits = read_splits();
  json_ = {{"world", r_.world},
           {"epsilon", r_.epsilon},
           {"stde_forms", r_.stde_forms},
           {"sample", r_.sample},
           {"max_steps", config_.task.max_steps},
           {"splits", nlohmann::json::array()}};
  write_caption();
  taught_ = checkpoint_lstde_config(settings_.front().fact.front());
  for (const auto& split : splits) run_split(split);
  return {json_, md_.markdown(), md_.table_list()};
}

}  // namespace

LstdeExperimentResult run_lstde_experiment(const LstdeExperimentRequest& r,
                                           const std::function<void(const std::string&)>& progress) {
  return LstdeExperiment(r, progress).run();
}

void write_lstde_into_readme(const std::string& path, const std::string& markdown, const std::string& world) {
  replace_marked_section(path, world == "houses" ? "experiment lstde houses" : "experiment lstde", markdown);
}

}  // namespace segnav::models::lstde
