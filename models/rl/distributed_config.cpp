#include "models/rl/distributed_config.h"

#include "sims/core/environment.h"

namespace segnav::models::rl {
std::string first_slurm_host(const std::string& list) {
  const auto bracket = list.find('['), comma = list.find(',');
  if (bracket == std::string::npos || (comma != std::string::npos && comma < bracket)) return list.substr(0, comma);
  auto end = bracket + 1;
  while (end < list.size() && list[end] != '-' && list[end] != ',' && list[end] != ']') ++end;
  return list.substr(0, bracket) + list.substr(bracket + 1, end - bracket - 1);
}

bool is_loopback_address(const std::string& addr) {
  return addr == "localhost" || addr == "::1" || addr.rfind("127.", 0) == 0;
}

bool distributed_from_slurm(DistributedConfig& config) {
  const char* rank = std::getenv("SLURM_PROCID");
  const char* tasks = std::getenv("SLURM_NTASKS");
  if (!rank || !tasks) return false;
  config.rank = std::atoi(rank);
  config.world_size = std::atoi(tasks);
  config.master_addr = env_text("MASTER_ADDR", first_slurm_host(env_text("SLURM_JOB_NODELIST", "127.0.0.1")));
  config.master_port = env_int("MASTER_PORT", 29500 + env_int("SLURM_JOB_ID", 0) % 10000);
  SEGNAV_CHECK(config.world_size >= 1 && config.rank >= 0 && config.rank < config.world_size,
               "SLURM_PROCID " + std::string(rank) + " is outside SLURM_NTASKS " + tasks);
  return true;
}

}  // namespace segnav::models::rl
