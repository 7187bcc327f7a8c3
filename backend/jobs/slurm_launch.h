// The batch step of a Slurm job (`segnav launch --job ID --data DIR`, what the Slurm executor's
// batch script runs): it starts the job's tasks with srun, one `segnav worker` per task, and
// decides what happens when they end.
//   - All ranks exit 0, or rank 0 does (a SAC learner finishes without a lost client): the job
//     succeeded (or stopped and saved on SIGTERM).
//   - SIGUSR1 (scancel -b --signal=USR1, or Slurm's --signal before a preemption): forwarded to the
//     tasks, which stop and save their resume state; then `scontrol requeue` the job. A rank that
//     got SIGUSR1 itself (scancel --signal=USR1 without -b) asks for the same.
//   - A rank was lost (killed, or its node died; it recorded no end): every rank has stopped (the
//     others exit with kPeerLostStatus), and srun runs again with the ranks that remain, which
//     resume from the last resume state: torchrun's elastic semantics, with no rendezvous of our
//     own. At most `max_restarts` times, and never below `min_ranks`.
//   - A rank failed with an error: the job fails with it (restarting would repeat it).
// Restarts, the world size and each attempt are written to DATA/jobs/ID/launch.json, which the
// server reads for the dashboard.
#pragma once

#include <cstdint>
#include <string>

namespace segnav::backend::jobs {

int run_launcher(std::int64_t job_id, const std::string& data_dir);

}  // namespace segnav::backend::jobs
