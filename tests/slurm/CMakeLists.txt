# Jobs on a real Slurm cluster that each test starts (slurm_cluster.sh, as root, on 127.0.0.1):
# the Slurm executor, DD-PPO under srun, preemption, lost ranks, secrets, scancel. One cluster at
# a time (RESOURCE_LOCK): each test's cluster has all of this machine's CPUs. They start first
# (COST), so that their chain of about two minutes runs beside the other tests, not after them.
add_executable(slurm_test slurm_test.cpp)
target_link_libraries(slurm_test PRIVATE segnav_backend GTest::gtest GTest::gtest_main)
target_include_directories(slurm_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(slurm_test PRIVATE SEGNAV_BINARY_DEFAULT="$<TARGET_FILE:segnav>"
                           SEGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
segnav_test_options(slurm_test)
add_dependencies(slurm_test segnav)
# PROPERTIES is one flat list of names and values: a property's value may not be a list, or it
# splits into names (one label only here, so RESOURCE_LOCK and TIMEOUT hold).
gtest_discover_tests(slurm_test DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 420 RESOURCE_LOCK slurm COST 150
                                ENVIRONMENT SEGNAV_BINARY=$<TARGET_FILE:segnav> ENVIRONMENT_MODIFICATION ${SEGNAV_TEST_OMP})
