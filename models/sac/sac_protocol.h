// What the SAC learner and its clients agree on besides the messages (sac_messages.h): the store's
// keys, the goodbye and farewell markers, and how replay streams are numbered. Shared by
// sac_learner.cpp and the clients (sac_client.cpp, sac_worker.cpp, sac_evaluator.cpp).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "models/sac/sac_link.h"

namespace segnav::models::sac {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

inline constexpr const char* kStopKey = "sac/stop";        // raised by the learner at its end
inline constexpr const char* kClientsKey = "sac/clients";  // a counter: the ids handed out so far
inline constexpr std::int64_t kGoodbye = -1;   // a transition chunk's sequence / a report's episode
inline constexpr std::int64_t kFarewell = -1;  // the parameter version answering a goodbye
inline constexpr std::int64_t kStreamsPerClient = 1 << 16;  // replay stream = client id x this + env

inline std::string client_key(std::int64_t id) { return "sac/client/" + std::to_string(id); }

inline std::string role_and_id(ClientRole role, std::int64_t id) {
  return std::string(client_role_name(role)) + " " + std::to_string(id);
}

}  // namespace segnav::models::sac
