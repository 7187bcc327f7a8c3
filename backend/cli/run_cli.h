// Parses and runs a CLI11 app the segnav way: usage errors as CLI11 prints them, segnav::Error as
// "error: <message>" with exit status 2. Shared by the segnav executable and test tools.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>

#include "sims/core/check.h"

namespace segnav::backend::cli {

inline int run_cli(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}

}  // namespace segnav::backend::cli
