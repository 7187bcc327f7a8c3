// Parses and runs a CLI11 app the segnav way: usage errors as CLI11 prints them; any failure of a
// command — segnav::Error, a filesystem error, a torch error, any other exception — as one line
// "error: <message>" (a message's first line) with exit status 2. Nothing reaches std::terminate.
// Shared by the segnav executable and test tools.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "sims/core/check.h"

namespace segnav::backend::cli {

inline int run_cli(CLI::App& app, int argc, char** argv) {
  auto fail = [](const std::string& message) {
    // Torch errors carry a backtrace after their first line.
    std::fprintf(stderr, "error: %s\n", message.substr(0, message.find('\n')).c_str());
    return 2;
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const Error& e) {
    return fail(e.what());
  } catch (const std::exception& e) {
    return fail(e.what());
  } catch (...) {
    return fail("an unknown exception");
  }
  return 0;
}

}  // namespace segnav::backend::cli
