// Where a data-parallel rank finds its peers: world size, rank and the TCPStore rendezvous.
// Torch-free, for the command line.
#pragma once

#include <string>

#include "sims/core/check.h"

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

// A collective failed because a peer rank died or stopped answering: nothing is wrong with this
// rank, and a launcher may restart the job without the lost one (backend/jobs/slurm_launch.h).
class PeerLostError : public Error {
 public:
  using Error::Error;
};

// Under srun (SLURM_PROCID and SLURM_NTASKS set), as habitat-lab's ddp_utils reads them: rank and
// world size from Slurm, the rendezvous at MASTER_ADDR (else the first node of
// SLURM_JOB_NODELIST) and MASTER_PORT (else 29500 + SLURM_JOB_ID % 10000). Returns false, leaving
// `config` as it is, outside Slurm: explicit flags work there.
bool distributed_from_slurm(DistributedConfig& config);

// 127.0.0.0/8, localhost, ::1: an address other machines cannot reach this one by.
bool is_loopback_address(const std::string& addr);

// The first host of a Slurm host list: "node[03-05,7],gpu1" -> "node03".
std::string first_slurm_host(const std::string& node_list);

}  // namespace segnav::models::rl
