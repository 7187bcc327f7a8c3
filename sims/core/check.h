// The error policy of segnav, in one place.
//
// - SEGNAV_ASSERT: a programmer error (a broken invariant inside the code). It aborts with the
//   location; it is never used for anything a user can cause.
// - segnav::Error / SEGNAV_CHECK: what a user can cause (a bad file, a bad config, a bad request).
//   The message says what is wrong, names the offending input, and says what to do about it.
//   These exceptions cross module boundaries; the command line prints them, the server turns them
//   into JSON errors.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace segnav {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace segnav

#define SEGNAV_CHECK(condition, message)                                \
  do {                                                                  \
    if (!(condition)) throw ::segnav::Error(std::string() + (message)); \
  } while (0)

#define SEGNAV_ASSERT(condition)                                                             \
  do {                                                                                       \
    if (!(condition)) {                                                                      \
      std::fprintf(stderr, "%s:%d: assertion failed: %s\n", __FILE__, __LINE__, #condition); \
      std::abort();                                                                          \
    }                                                                                        \
  } while (0)
