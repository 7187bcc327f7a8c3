// L-sTDE: depth, the object features S, the goal G and the layout experience Z into a GRU, acting
// with a, a-bar, sTDE or a without the layout (models/lstde/lstde_agent.h). Its object features
// come from the ground-truth semantics and detections, or from the segmenter's masks on RGB.
#include "models/agents/agent_registry.h"
#include "models/lstde/lstde_agent.h"

namespace segnav::models::agents {
namespace {

struct LstdeOptions {
  std::string navigate = "a", intervention = "zero", stde_form = "paper", counterfactual, detections = "ground_truth";
  double epsilon = lstde::kDefaultEpsilon;
  double stde_max_weight = -1;  // negative: the form's own cap
};

const FieldTable<LstdeOptions>& lstde_table() {
  static const auto t = FieldTable<LstdeOptions>()
      .choice("navigate", &LstdeOptions::navigate, {"a", "abar", "stde", "a-nolayout"},
              "act with a (the fact logits), abar (the counterfactual), stde (a - ReLU(D - epsilon) abar) or a-nolayout "
              "(the fact model with w's goal row uniform: the layout removed)")
      .choice("do", &LstdeOptions::intervention, {"zero", "random"}, "abar's intervention on S and G")
      .add("epsilon", &LstdeOptions::epsilon, "sTDE's layout-gap threshold", {0, 1000})
      .choice("stde_form", &LstdeOptions::stde_form, {"paper", "released", "layout"},
              "paper (a - s abar, Alg. 3), released (a + s (a - abar), the authors' released code) or layout "
              "(a - s (a - a_nolayout)); s = min(ReLU(D - epsilon), max weight)")
      .add("stde_max_weight", &LstdeOptions::stde_max_weight,
           "cap on sTDE's weight s (negative: none for paper, 0.8 for released, 1 for layout)", {-1, 1000})
      .add("counterfactual", &LstdeOptions::counterfactual,
           "setting II: a separately trained counterfactual model (empty: abar from the checkpoint)")
      .choice("detections", &LstdeOptions::detections, {"ground_truth", "predicted"},
              "ground_truth (instance ids) or predicted (the segmenter's masks on RGB, no ground truth)");
  return t;
}

}  // namespace

void register_lstde_agent(AgentRegistry& registry) {
  auto e = learned_agent("lstde",
                         "an L-sTDE checkpoint: object features, the goal and the layout experience into a GRU, with sTDE",
                         "lstde");
  e.camera_from_checkpoint = true;
  e.reads_segmenter = true;
  e.options = AgentOptions::of(lstde_table());
  e.check = [](const nlohmann::json& options, const AgentInputs& inputs, const OptionName& shown) {
    const auto o = read_options(lstde_table(), options);
    const bool predicted = o.detections == "predicted";
    SEGNAV_CHECK(!predicted || !inputs.segmenter.empty(),
                 shown("detections") + " predicted needs " + shown("segmenter") + " CHECKPOINT");
    SEGNAV_CHECK(inputs.masks != MaskSource::kSegmenter || predicted,
                 "agent lstde reads the segmenter's masks only with " + shown("detections") + " predicted");
    SEGNAV_CHECK(inputs.masks != MaskSource::kOwn, "agent lstde does not segment for itself");
  };
  e.privileged = [](const nlohmann::json& options, const AgentInputs&) {
    return read_options(lstde_table(), options).detections == "predicted" ? std::vector<std::string>{}
                                                                          : std::vector<std::string>{"gt-detections"};
  };
  e.more_checkpoints = [](const nlohmann::json& options) {
    return std::vector<std::string>{read_options(lstde_table(), options).counterfactual};
  };
  e.make = [](const nlohmann::json& options, const AgentInputs& inputs, sim::task::TaskConfig& task) {
    const auto given = read_options(lstde_table(), options);
    lstde::LstdeAgentOptions o;
    o.navigate = lstde::navigate_from_name(given.navigate);
    o.intervention = lstde::intervention_from_name(given.intervention);
    o.epsilon = given.epsilon;
    o.stde_form = lstde::stde_form_from_name(given.stde_form);
    if (given.stde_max_weight >= 0) o.max_weight = given.stde_max_weight;
    o.counterfactual_checkpoint = given.counterfactual;
    o.device = inputs.device;
    o.sample = inputs.sample;
    o.seed = inputs.seed;
    o.watch_counterfactual = inputs.watch_counterfactual;
    if (given.detections == "predicted") {
      o.segmenter = inputs.segmenter;
      task.rgb = true;  // the segmenter reads RGB
    }
    auto made = lstde::load_lstde_agent(inputs.checkpoint, o);
    BuiltAgent b;
    b.lstde = made.get();
    b.agent = std::move(made);
    b.description = "L-sTDE " + inputs.checkpoint + " navigating with " + lstde::navigate_name(o.navigate) + " (do " +
                    lstde::intervention_name(o.intervention) + ", epsilon " + std::to_string(o.epsilon) + ", sTDE form " +
                    lstde::stde_form_name(o.stde_form) + ")";
    return b;
  };
  registry.add(std::move(e));
}

}  // namespace segnav::models::agents
