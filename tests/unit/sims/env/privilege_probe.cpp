// Compiled twice by CTest (tests/unit/sims/CMakeLists.txt): as it is, it must build (the control);
// with PROBE_REACHES_SIMULATOR, a learned agent tries to take the simulator by overriding drive(),
// and the build must fail on drive() being final.
#include "sims/env/agents.h"

namespace {

class Probe : public segnav::sim::env::LearnedAgent {
 public:
  std::string name() const override { return "probe"; }
  std::vector<std::string> sensors() const override { return {"depth"}; }
  std::vector<segnav::sim::nav::Action> act(const segnav::sim::env::ObservationBatch& obs) override {
    return std::vector<segnav::sim::nav::Action>(static_cast<std::size_t>(obs.envs));
  }
#ifdef PROBE_REACHES_SIMULATOR
  std::vector<segnav::sim::nav::Action> drive(segnav::sim::env::SimulatorAccess& sim) override {
    return {sim.env(0).oracle_action()};
  }
#endif
};

}  // namespace

std::unique_ptr<segnav::sim::env::Agent> make_privilege_probe() { return std::make_unique<Probe>(); }
