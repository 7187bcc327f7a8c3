// Every kind segnav ships, one registration per jobs/<name>_job.cpp.
#include "backend/jobs/job_kind.h"

namespace segnav::backend::jobs {

void register_eval_job(JobKindRegistry& registry);
void register_train_goalreacher_job(JobKindRegistry& registry);
void register_train_lstde_job(JobKindRegistry& registry);
void register_train_sac_job(JobKindRegistry& registry);
void register_train_downstream_job(JobKindRegistry& registry);
void register_segmenter_jobs(JobKindRegistry& registry);  // train-segmenter, eval-segmenter
void register_segdt_jobs(JobKindRegistry& registry);      // train-segdt
void register_experiment_job(JobKindRegistry& registry);  // experiment
void register_video_job(JobKindRegistry& registry);       // render-video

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
