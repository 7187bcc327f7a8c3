# End-to-end tests: a real `segnav serve`, driven by Node (the browser through playwright-core and
# Debian's chromium; DDS through `segnav telemetry echo`).
find_program(SEGNAV_NODE node)
if(SEGNAV_NODE)
  add_test(NAME e2e_dashboard COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_dashboard_test.sh $<TARGET_FILE:segnav>)
  add_test(NAME e2e_dds_job COMMAND ${SEGNAV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/dds_job.test.mjs)
  set_tests_properties(e2e_dds_job PROPERTIES ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav>)
  # One at a time, and first (COST): each is a server with its jobs, and both together take two
  # minutes that the other core spends on the unit tests.
  set_tests_properties(e2e_dashboard e2e_dds_job PROPERTIES LABELS e2e TIMEOUT 600 RESOURCE_LOCK e2e COST 200
                       ENVIRONMENT_MODIFICATION "SEGNAV_TEST_OUT=set:${PROJECT_BINARY_DIR}/test-output/e2e;${SEGNAV_TEST_OMP}")
endif()
