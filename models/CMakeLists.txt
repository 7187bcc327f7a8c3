# segnav_models: libtorch networks and training. Sees sims/ only through observation structs
# (the training loop in rl/trainer.cpp drives sims/env's VectorEnv).
add_library(segnav_models
  core/torch_runtime.cpp
  core/result_tables.cpp
  core/test_ledger.cpp
  core/checkpoint.cpp
  core/paper_values.cpp
  core/supervised_loop.cpp
  core/seed_statistics.cpp
  policy/goalreacher_config.cpp
  policy/goalreacher.cpp
  rl/ppo.cpp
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
  sac/sac_learner.cpp
  sac/sac_client.cpp
  sac/sac_worker.cpp
  sac/sac_evaluator.cpp
  sac/sac_experiment.cpp
  sac/sac_selection.cpp
  downstream/downstream_config.cpp
  downstream/downstream_networks.cpp
  downstream/downstream_training.cpp
  downstream/downstream_experiment.cpp
  world/world_experiment.cpp
  agents/agent_registry.cpp
  experiments/experiment_registry.cpp
)
# The registries' entries: a new agent or experiment is one file here (and its line in the
# registry's .cpp), found by this glob.
file(GLOB segnav_registry_entries CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/agents/*_entr*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/experiments/*_entry.cpp)
target_sources(segnav_models PRIVATE ${segnav_registry_entries})
target_include_directories(segnav_models PUBLIC ${PROJECT_SOURCE_DIR})

# The papers' numbers (papers/*.json, core/paper_values.h) are compiled in: a run never depends on
# the source tree, and editing a file reconfigures.
file(GLOB segnav_paper_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/papers/*.json)
set(SEGNAV_PAPER_ENTRIES "")
foreach(paper_file IN LISTS segnav_paper_files)
  get_filename_component(paper_name ${paper_file} NAME_WE)
  file(READ ${paper_file} paper_text)
  string(APPEND SEGNAV_PAPER_ENTRIES "      {\"${paper_name}\", R\"segnav_paper(${paper_text})segnav_paper\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${paper_file})
endforeach()
configure_file(core/paper_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/paper_data.cpp @ONLY)
target_sources(segnav_models PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/paper_data.cpp)
# Torch's exported flags (ABI, OpenMP) come with the target; keep them PUBLIC for includers.
# OpenMP is PUBLIC too (torch_runtime sets a thread's own OpenMP team size): every file that
# includes libtorch then compiles with the flags of the one precompiled header below.
find_package(OpenMP REQUIRED)
target_link_libraries(segnav_models PUBLIC segnav_sim ${TORCH_LIBRARIES} OpenMP::OpenMP_CXX)
target_compile_options(segnav_models PRIVATE -Wno-unused-parameter)

# libtorch's headers take most of the compile time of every file that includes them (about 8 of
# 13 s for an empty file): they are parsed once, into segnav_models' precompiled header, and
# every file that includes them, here, in backend/ and in tests/, reuses it. A file includes
# them when it or a project header it includes (followed recursively) names <torch/...>,
# <ATen/...> or <c10/...>; the others are compiled without it, since loading the header costs
# about 5 s.
option(SEGNAV_PCH "Precompile libtorch's headers once for every file that includes them" ON)

function(_segnav_includes_torch file result)
  get_property(known GLOBAL PROPERTY "_segnav_torch_${file}" SET)
  if(known)
    get_property(value GLOBAL PROPERTY "_segnav_torch_${file}")
    set(${result} ${value} PARENT_SCOPE)
    return()
  endif()
  set_property(GLOBAL PROPERTY "_segnav_torch_${file}" FALSE)  # a cycle ends here
  set(value FALSE)
  if(EXISTS "${file}")
    file(STRINGS "${file}" includes REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
    foreach(line IN LISTS includes)
      if(line MATCHES "<(torch|ATen|c10)/")
        set(value TRUE)
        break()
      endif()
      if(line MATCHES "\"((sims|models|backend|tests)/[^\"]+)\"")
        _segnav_includes_torch("${PROJECT_SOURCE_DIR}/${CMAKE_MATCH_1}" nested)
        if(nested)
          set(value TRUE)
          break()
        endif()
      endif()
    endforeach()
  endif()
  set_property(GLOBAL PROPERTY "_segnav_torch_${file}" ${value})
  set(${result} ${value} PARENT_SCOPE)
endfunction()

# segnav_torch_pch(<target>): the target's files that include libtorch use the precompiled header.
function(segnav_torch_pch target)
  if(NOT SEGNAV_PCH)
    return()
  endif()
  get_target_property(sources ${target} SOURCES)
  get_target_property(dir ${target} SOURCE_DIR)
  set(using FALSE)
  foreach(source IN LISTS sources)
    if(NOT source MATCHES "\\.(cpp|cc|cxx)$")
      continue()
    endif()
    cmake_path(ABSOLUTE_PATH source BASE_DIRECTORY "${dir}" OUTPUT_VARIABLE path)
    _segnav_includes_torch("${path}" torch)
    if(torch)
      set(using TRUE)
    else()
      set_source_files_properties(${source} TARGET_DIRECTORY ${target} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
    endif()
  endforeach()
  if(target STREQUAL "segnav_models")
    target_precompile_headers(segnav_models PRIVATE <torch/torch.h>)
  elseif(using)
    target_precompile_headers(${target} REUSE_FROM segnav_models)
  endif()
endfunction()

segnav_torch_pch(segnav_models)
