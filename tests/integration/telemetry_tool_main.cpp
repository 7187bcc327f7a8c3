// segnav_telemetry_tool: the telemetry commands of segnav (backend/cli/telemetry_commands.cpp) in an
// executable of their own, so the DDS integration tests need not link the whole segnav (libtorch).
#include <CLI/CLI.hpp>
#include <cstdio>

#include "sims/core/check.h"

namespace segnav::backend::cli {
void add_telemetry_commands(CLI::App& app);
}

int main(int argc, char** argv) {
  CLI::App app{"segnav telemetry commands (test tool)"};
  app.require_subcommand(1);
  segnav::backend::cli::add_telemetry_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const segnav::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}
