// The registration functions of every shipped job kind, one per kind.
#pragma once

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

}  // namespace segnav::backend::jobs
