# Tests mirror the source tree: tests/unit/<module>/<folder>/<file>_test.cpp tests
# <module>/<folder>/<file>, with the helpers a folder's tests share beside them.
# Adding a test is one line: segnav_add_test(<name> <source> <library>).
include(GoogleTest)

function(segnav_add_test name source library)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${library} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  segnav_torch_pch(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

add_subdirectory(unit)
add_subdirectory(integration)
add_subdirectory(e2e)
add_subdirectory(slurm)
