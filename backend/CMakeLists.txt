# segnav_backend: the command line now; the HTTP/WebSocket server, job supervisor, store and DDS
# telemetry join it. Sits on both sims/ and models/.
add_library(segnav_backend
  cli/scene_source.cpp
  cli/scene_commands.cpp
  cli/render_commands.cpp
  cli/bench_commands.cpp
  cli/task_options.cpp
  cli/nav_commands.cpp
)
target_include_directories(segnav_backend PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(segnav_backend
  PUBLIC segnav_sim segnav_models CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)

add_executable(segnav main.cpp)
target_link_libraries(segnav PRIVATE segnav_backend)
