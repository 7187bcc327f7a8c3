# segnav_models: libtorch networks and training. Sees sims/ only through observation structs
# (the training loop in rl/trainer.cpp drives sims/env's VectorEnv).
add_library(segnav_models
  core/torch_runtime.cpp
  core/result_tables.cpp
  core/test_ledger.cpp
  policy/goalreacher_config.cpp
  policy/goalreacher.cpp
  rl/ppo.cpp
  rl/checkpoint.cpp
  rl/data_parallel.cpp
  rl/distributed_config.cpp
  rl/trainer.cpp
  seg/segmenter_config.cpp
  seg/hungarian.cpp
  seg/segmenter.cpp
  seg/segmentation_loss.cpp
  seg/segmenter_trainer.cpp
  seg/predicted_mask_agent.cpp
  segdt/segdt_config.cpp
  segdt/segdt.cpp
  segdt/segdt_trainer.cpp
  segdt/segdt_training.cpp
  segdt/segdt_online.cpp
  segdt/segdt_agent.cpp
  segdt/trajectory_recorder.cpp
  segdt/segdt_experiment.cpp
  lstde/layout_estimator.cpp
  lstde/lstde_config.cpp
  lstde/lstde_net.cpp
  lstde/lstde_agent.cpp
  lstde/lstde_training.cpp
  lstde/lstde_experiment.cpp
  sac/sac_config.cpp
  sac/sac_networks.cpp
  sac/sac_update.cpp
  sac/sac_replay.cpp
  sac/sac_observation.cpp
  sac/sac_link.cpp
  sac/sac_messages.cpp
  sac/sac_evaluation.cpp
  sac/sac_distributed.cpp
  sac/sac_experiment.cpp
  sac/sac_selection.cpp
  downstream/downstream_config.cpp
  downstream/downstream_networks.cpp
  downstream/downstream_training.cpp
  downstream/downstream_experiment.cpp
  world/world_experiment.cpp
  agents/agent_registry.cpp
  agents/oracle_entries.cpp
  agents/goalreacher_entry.cpp
  agents/segdt_entry.cpp
  agents/lstde_entry.cpp
  agents/sac_entry.cpp
)
target_include_directories(segnav_models PUBLIC ${PROJECT_SOURCE_DIR})
# Torch's exported flags (ABI, OpenMP) come with the target; keep them PUBLIC for includers.
find_package(OpenMP REQUIRED)  # torch_runtime sets a thread's own OpenMP team size
target_link_libraries(segnav_models PUBLIC segnav_sim ${TORCH_LIBRARIES} PRIVATE OpenMP::OpenMP_CXX)
target_compile_options(segnav_models PRIVATE -Wno-unused-parameter)
