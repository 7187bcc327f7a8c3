// A SAC learner with its rollout workers and evaluation agents as local processes: each client is
// `segnav train sac --role worker|evaluator` on the learner's store port, its output on this
// process's stderr. Clients leave when the learner raises its stop flag; any that linger past
// the config's timeout are killed. Used by `segnav train sac`, `segnav bench sac` and the
// train-sac job kind.
#pragma once

#include "models/sac/sac_distributed.h"

namespace segnav::backend::jobs {

models::sac::LearnerResult run_local_learner(const models::sac::LearnerOptions& options, int workers, int evaluators,
                                             int client_threads, models::sac::LearnerHooks hooks);

}  // namespace segnav::backend::jobs
