// A job's process environment: the server's, with the entries a job sets replacing the server's
// and a prefix dropped, and OpenMP's idle threads asleep unless the server names a policy.
#include "backend/jobs/process.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace segnav::backend::jobs {
namespace {

// The exit status of `sh -c script` spawned with `environment`.
int run_with(const std::string& script, const std::vector<std::string>& environment) {
  pid_t pid = -1;
  EXPECT_EQ(spawn_process({"sh", "-c", script}, environment, nullptr, pid), 0);
  return wait_for_exit(pid);
}

TEST(JobProcess, SeesTheServersEnvironmentWithTheJobsEntriesInstead) {
  ::setenv("SEGNAV_TEST_KEPT", "kept", 1);
  ::setenv("SEGNAV_EVENT_PORT", "9", 1);
  ::setenv("SEGNAV_TEST_REPLACED", "old", 1);
  const auto env = job_environment({"SEGNAV_TEST_REPLACED=new", "SEGNAV_EVENT_FD=3"}, "SEGNAV_EVENT_");
  EXPECT_EQ(run_with(R"(test "$SEGNAV_TEST_KEPT" = kept && test "$SEGNAV_TEST_REPLACED" = new && )"
                     R"(test "$SEGNAV_EVENT_FD" = 3 && test -z "$SEGNAV_EVENT_PORT")",
                     env),
            0);
}

TEST(JobProcess, RunsOpenMpPassiveUnlessTheServerNamesAPolicy) {
  const char* before = std::getenv("OMP_WAIT_POLICY");
  const std::string saved = before ? before : "";
  ::unsetenv("OMP_WAIT_POLICY");
  EXPECT_EQ(run_with(R"(test "$OMP_WAIT_POLICY" = PASSIVE)", job_environment({})), 0);
  EXPECT_NE(run_with(R"(test "$OMP_WAIT_POLICY" = PASSIVE)", environment_with({})), 0) << "only a job's";
  ::setenv("OMP_WAIT_POLICY", "ACTIVE", 1);
  EXPECT_EQ(run_with(R"(test "$OMP_WAIT_POLICY" = ACTIVE)", job_environment({})), 0);
  if (before) ::setenv("OMP_WAIT_POLICY", saved.c_str(), 1);
  else ::unsetenv("OMP_WAIT_POLICY");
}

}  // namespace
}  // namespace segnav::backend::jobs
