# Integration tests: real processes talking to each other (DDS, server, multi-process).
# Adding a GoogleTest one is one line: segnav_add_integration_test(<name> <source> <library>).
function(segnav_add_integration_test name source library)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${library} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120)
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
add_executable(server_test server_test.cpp)
target_link_libraries(server_test PRIVATE GTest::gtest GTest::gtest_main Boost::boost Threads::Threads
                      nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_compile_definitions(server_test PRIVATE SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>")
target_include_directories(server_test PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(server_test segnav)
gtest_discover_tests(server_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# `segnav bench all` with real child benchmark processes and a README written from its document.
add_executable(bench_all_test bench_all_test.cpp)
target_link_libraries(bench_all_test PRIVATE GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(bench_all_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>")
target_include_directories(bench_all_test PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(bench_all_test segnav)
gtest_discover_tests(bench_all_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# Bad command-line input (missing files, folders as files, wrong kinds, unwritable outputs) against
# the real executable: exit status 2 and one error line naming the input.
add_executable(cli_errors_test cli_errors_test.cpp)
target_link_libraries(cli_errors_test PRIVATE GTest::gtest GTest::gtest_main)
target_include_directories(cli_errors_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(cli_errors_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>"
                           SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(cli_errors_test segnav)
gtest_discover_tests(cli_errors_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# A bounded soak of the service (about a minute): viewers come and go while jobs run, stop and die.
add_executable(soak_test soak_test.cpp)
target_link_libraries(soak_test PRIVATE GTest::gtest GTest::gtest_main Boost::boost Threads::Threads
                      nlohmann_json::nlohmann_json)
target_include_directories(soak_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(soak_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>")
add_dependencies(soak_test segnav)
gtest_discover_tests(soak_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# A researcher's own scene files through the real executable: episodes, checks, eval, warnings.
add_executable(user_scenes_cli_test user_scenes_cli_test.cpp)
target_link_libraries(user_scenes_cli_test PRIVATE segnav_sim GTest::gtest GTest::gtest_main)
target_include_directories(user_scenes_cli_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(user_scenes_cli_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>"
                           SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(user_scenes_cli_test segnav)
gtest_discover_tests(user_scenes_cli_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# Distributed SAC as processes: a learner with worker and evaluator children, one worker killed.
add_executable(sac_processes_test sac_processes_test.cpp)
target_link_libraries(sac_processes_test PRIVATE GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(sac_processes_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(sac_processes_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>")
add_dependencies(sac_processes_test segnav)
gtest_discover_tests(sac_processes_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# The downstream 3D tasks as real processes: datasets, a training run, the Table 3 experiment.
add_executable(downstream_cli_test downstream_cli_test.cpp)
target_link_libraries(downstream_cli_test PRIVATE GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(downstream_cli_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(downstream_cli_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>"
                           SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(downstream_cli_test segnav)
gtest_discover_tests(downstream_cli_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# The Scenes page's endpoints against a real `segnav serve`: sets, files, info, views, maps, errors.
add_executable(scenes_api_test scenes_api_test.cpp)
target_link_libraries(scenes_api_test PRIVATE GTest::gtest GTest::gtest_main Boost::boost Threads::Threads
                      nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(scenes_api_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(scenes_api_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>")
add_dependencies(scenes_api_test segnav)
gtest_discover_tests(scenes_api_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# Episode videos, chart images and their errors against a real server, its store and the CLI;
# frames are compared with fresh renders in-process (segnav_backend).
add_executable(media_test media_test.cpp)
target_link_libraries(media_test PRIVATE segnav_backend GTest::gtest GTest::gtest_main PkgConfig::WEBPDEMUX)
target_compile_definitions(media_test PRIVATE SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>")
target_include_directories(media_test PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(media_test segnav)
gtest_discover_tests(media_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)

# The test ledger through the real command line (segnav eval on test scenes, refused, --again).
add_executable(test_ledger_cli_test test_ledger_cli_test.cpp)
target_link_libraries(test_ledger_cli_test PRIVATE GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(test_ledger_cli_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_ledger_cli_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>"
                           SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_ledger_cli_test segnav)
gtest_discover_tests(test_ledger_cli_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)
