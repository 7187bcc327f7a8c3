# Tests mirror the source tree: tests/unit/<module>/<folder>/<file>_test.cpp tests
# <module>/<folder>/<file>, with the helpers a folder's tests share beside them.
# Adding a test is one line: segnav_add_test(<name> <source> <library> [COST <seconds>]).
include(GoogleTest)

# Test code compiles at -O1: it calls into the libraries (built -O3) and is mostly assertions,
# which -O3 spends a third more compile time on for nothing the tests notice.
function(segnav_test_options name)
  target_compile_options(${name} PRIVATE -O1)
endfunction()

# Every test runs with OpenMP's idle threads asleep (OMP_WAIT_POLICY=PASSIVE, as the server gives
# its jobs: backend/jobs/process.h): under ctest -j2 two libtorch processes whose threads spin
# starve each other, a 10 s test taking 90 s.
set(SEGNAV_TEST_OMP "OMP_WAIT_POLICY=set:PASSIVE")

# COST (optional, seconds): the longest tests start first, so that a fresh build without CTest's
# timing records still keeps both cores busy to the end.
function(segnav_add_test name source library)
  cmake_parse_arguments(ARG "" "COST" "" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${library} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  segnav_test_options(${name})
  segnav_torch_pch(${name})
  set(cost 0)
  if(ARG_COST)
    set(cost ${ARG_COST})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS unit COST ${cost} ENVIRONMENT_MODIFICATION ${SEGNAV_TEST_OMP})
endfunction()

add_subdirectory(unit)
add_subdirectory(integration)
add_subdirectory(e2e)
add_subdirectory(slurm)
