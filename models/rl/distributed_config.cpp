#include "models/rl/distributed_config.h"

#include <cstdlib>

namespace segnav::models::rl {
namespace {

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

}  // namespace

std::string first_slurm_host(const std::string& list) {
  const auto bracket = list.find('['), comma = list.find(',');
  if (bracket == std::string::npos || (comma != std::string::npos && comma < bracket)) return list.substr(0, comma);
  auto end = bracket + 1;
  while (end < list.size() && list[end] != '-' && list[end] != ',' && list[end] != ']') ++end;
  return list.substr(0, bracket) + list.substr(bracket + 1, end - bracket - 1);
}

bool distributed_from_slurm(DistributedConfig& config) {
  const char* rank = std::getenv("SLURM_PROCID");
  const char* tasks = std::getenv("SLURM_NTASKS");
  if (!rank || !tasks) return false;
  config.rank = std::atoi(rank);
  config.world_size = std::atoi(tasks);
  config.master_addr = env_or("MASTER_ADDR", first_slurm_host(env_or("SLURM_JOB_NODELIST", "127.0.0.1")));
  const std::string port = env_or("MASTER_PORT", "");
  config.master_port = !port.empty() ? std::atoi(port.c_str()) : 29500 + std::atoi(env_or("SLURM_JOB_ID", "0").c_str()) % 10000;
  SEGNAV_CHECK(config.world_size >= 1 && config.rank >= 0 && config.rank < config.world_size,
               "SLURM_PROCID " + std::string(rank) + " is outside SLURM_NTASKS " + tasks);
  return true;
}

}  // namespace segnav::models::rl
