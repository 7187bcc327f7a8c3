# segnav_backend: the command line now; the HTTP/WebSocket server, job supervisor, store and DDS
# telemetry join it. Sits on both sims/ and models/.
add_subdirectory(telemetry)
add_library(segnav_backend
  cli/scene_source.cpp
  cli/scene_commands.cpp
  cli/render_commands.cpp
  cli/bench_all.cpp
  cli/bench_commands.cpp
  cli/task_options.cpp
  cli/nav_commands.cpp
  cli/agent_flags.cpp
  cli/field_flags.cpp
  cli/dataset_commands.cpp
  cli/serve_commands.cpp
  cli/bench_stream.cpp
  cli/bench_events.cpp
  cli/telemetry_commands.cpp
  cli/train_flags.cpp
  cli/train_commands.cpp
  cli/segmenter_commands.cpp
  cli/segdt_commands.cpp
  cli/experiment_commands.cpp
  cli/sac_commands.cpp
  cli/downstream_commands.cpp
  cli/media_commands.cpp
  cli/provenance.cpp
  store/store.cpp
  jobs/job_kind.cpp
  jobs/builtin_kinds.cpp
  jobs/events.cpp
  jobs/job_context.cpp
  jobs/supervisor.cpp
  jobs/event_channel.cpp
  jobs/event_server.cpp
  jobs/local_executor.cpp
  jobs/process.cpp
  jobs/slurm_commands.cpp
  jobs/slurm_executor.cpp
  jobs/slurm_launch.cpp
  jobs/frame_composer.cpp
  jobs/job_episodes.cpp
  jobs/job_request.cpp
  jobs/sac_clients.cpp
  http/static_files.cpp
  http/reference_checkpoints.cpp
  media/replay_renderer.cpp
  media/episode_video.cpp
  media/video_file.cpp
  media/gif_encoder.cpp
  media/mask_runs.cpp
  media/stored_episode.cpp
  media/plot.cpp
  http/scene_summary.cpp
  http/scene_views.cpp
  http/scene_browser.cpp
  http/scene_routes.cpp
  http/server.cpp
  http/server_app.cpp
  http/api_routes.cpp
  http/http_session.cpp
  http/websocket_session.cpp
)
# The job kinds: a new kind is one jobs/<name>_job.cpp (found by this glob) and its line in
# jobs/builtin_kinds.cpp.
file(GLOB segnav_job_kinds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/jobs/*_job.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/jobs/*_jobs.cpp)
target_sources(segnav_backend PRIVATE ${segnav_job_kinds})
target_include_directories(segnav_backend PUBLIC ${PROJECT_SOURCE_DIR})
segnav_torch_pch(segnav_backend)  # models/CMakeLists.txt
target_link_libraries(segnav_backend
  PUBLIC segnav_sim segnav_models segnav_telemetry CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json
         Boost::boost SQLite::SQLite3 PkgConfig::WEBPMUX PkgConfig::CAIRO)
# The dashboard is served from the source tree unless --web says otherwise.
target_compile_definitions(segnav_backend PRIVATE SEGNAV_WEB_ROOT="${PROJECT_SOURCE_DIR}/web_static"
                                                  SEGNAV_REFERENCE_CHECKPOINTS="${PROJECT_SOURCE_DIR}/models/checkpoints"
                                                  SEGNAV_SOURCE_ROOT="${PROJECT_SOURCE_DIR}")

# uPlot comes from npm (package.json); the build copies it into the served folder.
if(EXISTS ${PROJECT_SOURCE_DIR}/node_modules/uplot/dist)
  add_custom_target(segnav_web_vendor ALL
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_SOURCE_DIR}/web_static/vendor/uplot
    COMMAND ${CMAKE_COMMAND} -E copy_if_different
            ${PROJECT_SOURCE_DIR}/node_modules/uplot/dist/uPlot.iife.min.js
            ${PROJECT_SOURCE_DIR}/node_modules/uplot/dist/uPlot.min.css
            ${PROJECT_SOURCE_DIR}/web_static/vendor/uplot/
    COMMENT "copying uPlot into web_static/vendor")
endif()

add_executable(segnav main.cpp)
target_link_libraries(segnav PRIVATE segnav_backend)
