#include "backend/jobs/builtin_kinds.h"

namespace segnav::backend::jobs {

const JobKindRegistry& builtin_job_kinds() {
  static const JobKindRegistry registry = [] {
    JobKindRegistry r;
    register_eval_job(r);  // a new kind is one more line here
    register_train_goalreacher_job(r);
    register_train_lstde_job(r);
    register_train_sac_job(r);
    register_train_downstream_job(r);
    register_segmenter_jobs(r);
    register_segdt_jobs(r);
    register_experiment_job(r);
    register_video_job(r);
    return r;
  }();
  return registry;
}

}  // namespace segnav::backend::jobs
