// Where a training job's run takes its ranks and its start, the same for every trainer with
// DD-PPO ranks (GoalReacher, L-sTDE, SegDT online):
//   - under srun, the ranks from Slurm (models::rl::distributed_from_slurm);
//   - a job restarted in its own folder (requeued, preempted, or after a lost rank) resumes from
//     its resume state, the folder's latest.pt (parameters, optimiser state, step counters; the
//     learning-rate schedule is a function of the step), and says so with a "resume" metric at
//     that step, from which the server trims what the lost run reported past it. A restart with
//     no state of its own says so at the step the job first started from.
#pragma once

#include <filesystem>
#include <string>

#include "backend/jobs/job_context.h"
#include "models/core/checkpoint.h"
#include "models/rl/distributed_config.h"
#include "sims/core/environment.h"

namespace segnav::backend::jobs {

// Under srun: the ranks from Slurm, logged; false outside Slurm (config unchanged).
inline bool place_ranks(JobContext& job, models::rl::DistributedConfig& d) {
  if (!models::rl::distributed_from_slurm(d)) return false;
  job.log("rank " + std::to_string(d.rank) + " of " + std::to_string(d.world_size) + ", rendezvous at " + d.master_addr +
          ":" + std::to_string(d.master_port));
  return true;
}

// The job's own resume state, out_dir/latest.pt, when it has one: `resume` becomes it, and the
// "resume" metric names the step the job continues from (`updates_are_steps`: the kind's train
// metrics count updates, as SAC's do, rather than environment steps).
inline void resume_from_job_state(JobContext& job, std::string& resume, const std::string& out_dir, const std::string& model,
                                  int world_size, bool updates_are_steps = false) {
  const auto state = std::filesystem::path(out_dir) / "latest.pt";
  const bool restarted = env_int("SEGNAV_ATTEMPT", 0) > 0 || env_int("SLURM_RESTART_COUNT", 0) > 0;
  if (std::filesystem::exists(state)) {
    resume = state.string();  // newer than any checkpoint the job started from
    job.log("resuming from this job's resume state " + resume);
  } else if (!restarted) {
    return;
  }
  const auto meta = resume.empty() ? models::CheckpointMeta{} : models::read_checkpoint_meta(resume, model);
  const long long step = updates_are_steps ? meta.updates : meta.step;
  job.log("continuing at step " + std::to_string(meta.step) + ", update " + std::to_string(meta.updates));
  job.metric("resume", step, {{"step", meta.step}, {"updates", meta.updates}, {"world_size", world_size}});
}

// Both, for an options struct with `distributed`, `out_dir` and `resume` (rl::TrainRun,
// segdt::SegDTTrainOptions); `model`: the checkpoint's model name.
template <class Run>
void place_run(JobContext& job, Run& run, const std::string& model) {
  place_ranks(job, run.distributed);
  resume_from_job_state(job, run.resume, run.out_dir, model, run.distributed.world_size);
}

}  // namespace segnav::backend::jobs
