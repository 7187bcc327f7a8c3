// The message of the segnav::Error a callable throws ("" when it throws none), for tests that check
// what an error says. SEGNAV_PRINT_ERRORS=1 prints each one (to read them all in one run).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include "sims/core/check.h"

namespace segnav::test {

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    if (std::getenv("SEGNAV_PRINT_ERRORS")) std::printf("error: %s\n", e.what());
    return e.what();
  }
  return "";
}

}  // namespace segnav::test
