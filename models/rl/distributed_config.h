// Where a data-parallel rank finds its peers: world size, rank and the TCPStore rendezvous.
// Torch-free, for the command line.
#pragma once

#include <string>

namespace segnav::models::rl {

struct DistributedConfig {
  int world_size = 1;
  int rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  // Rendezvous and every collective give up after this long, so that a rank that died makes the
  // others fail with an error instead of waiting forever.
  double timeout_s = 120;
};

}  // namespace segnav::models::rl
