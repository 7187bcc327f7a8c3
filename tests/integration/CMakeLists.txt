# Integration tests: real processes talking to each other (DDS, server, multi-process).
# Adding a GoogleTest one is one line: segnav_add_integration_test(<name> <source> <library>), or
# segnav_add_executable_test(<name> <source> [libraries...]) for one that runs the segnav binary.
function(segnav_add_integration_test name source library)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${library} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  segnav_test_options(${name})
  segnav_torch_pch(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS integration TIMEOUT 120 ENVIRONMENT_MODIFICATION ${SEGNAV_TEST_OMP})
endfunction()

# A test that drives the real `segnav` executable (CTest passes it in SEGNAV_BINARY; the build
# default is compiled in), linked with `ARGN` besides GoogleTest.
function(segnav_add_executable_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>"
                             SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  segnav_test_options(${name})
  add_dependencies(${name} segnav)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>
                                  ENVIRONMENT_MODIFICATION ${SEGNAV_TEST_OMP})
endfunction()

# DDS telemetry: the test drives segnav_telemetry_tool (segnav's telemetry commands alone) as
# publisher and subscriber processes.
add_executable(segnav_telemetry_tool telemetry_tool_main.cpp ${PROJECT_SOURCE_DIR}/backend/cli/telemetry_commands.cpp)
target_link_libraries(segnav_telemetry_tool PRIVATE segnav_telemetry CLI11::CLI11)
segnav_add_integration_test(telemetry_test telemetry_test.cpp nlohmann_json::nlohmann_json)
target_include_directories(telemetry_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(telemetry_test PRIVATE SEGNAV_TELEMETRY_TOOL="$<TARGET_FILE:segnav_telemetry_tool>")
add_dependencies(telemetry_test segnav_telemetry_tool)

# The service against a real `segnav serve` process (REST API, token, static files, limits, the
# WebSocket stream, killed workers, restarts). CTest passes the binary in SEGNAV_BINARY.
segnav_add_executable_test(server_test server_test.cpp Boost::boost Threads::Threads nlohmann_json::nlohmann_json ${OpenCV_LIBS})

# `segnav bench all` with real child benchmark processes and a README written from its document.
segnav_add_executable_test(bench_all_test bench_all_test.cpp nlohmann_json::nlohmann_json)

# Bad command-line input (missing files, folders as files, wrong kinds, unwritable outputs) against
# the real executable: exit status 2 and one error line naming the input.
segnav_add_executable_test(cli_errors_test cli_errors_test.cpp)

# A bounded soak of the service (about a minute): viewers come and go while jobs run, stop and die.
segnav_add_executable_test(soak_test soak_test.cpp Boost::boost Threads::Threads nlohmann_json::nlohmann_json)

# A researcher's own scene files through the real executable: episodes, checks, eval, warnings.
segnav_add_executable_test(user_scenes_cli_test user_scenes_cli_test.cpp segnav_sim)

# Distributed SAC as processes: a learner with worker and evaluator children, one worker killed.
segnav_add_executable_test(sac_processes_test sac_processes_test.cpp nlohmann_json::nlohmann_json)

# The downstream 3D tasks as real processes: datasets, a training run, the Table 3 experiment.
segnav_add_executable_test(downstream_cli_test downstream_cli_test.cpp nlohmann_json::nlohmann_json)

# The Scenes page's endpoints against a real `segnav serve`: sets, files, info, views, maps, errors.
segnav_add_executable_test(scenes_api_test scenes_api_test.cpp Boost::boost Threads::Threads nlohmann_json::nlohmann_json ${OpenCV_LIBS})

# Episode videos, chart images and their errors against a real server, its store and the CLI;
# frames are compared with fresh renders in-process (segnav_backend).
segnav_add_executable_test(media_test media_test.cpp segnav_backend PkgConfig::WEBPDEMUX)

# The test ledger through the real command line (segnav eval on test scenes, refused, --again).
segnav_add_executable_test(test_ledger_cli_test test_ledger_cli_test.cpp nlohmann_json::nlohmann_json)
