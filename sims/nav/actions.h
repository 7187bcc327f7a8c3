// The discrete action space of the navigation tasks and its step sizes. Shared by the follower,
// the environments and the policies (the numeric values are the policies' action indices).
#pragma once

#include <cstdint>

namespace segnav::sim::nav {

enum class Action : std::uint8_t {
  kStop = 0,
  kForward = 1,
  kTurnLeft = 2,
  kTurnRight = 3,
  kLookUp = 4,
  kLookDown = 5,
};
inline constexpr int kActionCount = 6;

// SegDT / Habitat ObjectNav: forward 0.25 m, turn 15°, look up/down 30°.
struct ActionSpec {
  float forward_m = 0.25f;
  float turn_deg = 15.f;
  float look_deg = 30.f;
};

inline const char* action_name(Action a) {
  switch (a) {
    case Action::kStop: return "stop";
    case Action::kForward: return "forward";
    case Action::kTurnLeft: return "turn_left";
    case Action::kTurnRight: return "turn_right";
    case Action::kLookUp: return "look_up";
    case Action::kLookDown: return "look_down";
  }
  return "unknown";
}

}  // namespace segnav::sim::nav
