// segnav_telemetry_tool: the telemetry commands of segnav (backend/cli/telemetry_commands.cpp) in an
// executable of their own, so the DDS integration tests need not link the whole segnav (libtorch).
#include <CLI/CLI.hpp>

#include "backend/cli/run_cli.h"

namespace segnav::backend::cli {
void add_telemetry_commands(CLI::App& app);
}

int main(int argc, char** argv) {
  CLI::App app{"segnav telemetry commands (test tool)"};
  app.require_subcommand(1);
  segnav::backend::cli::add_telemetry_commands(app);
  return segnav::backend::cli::run_cli(app, argc, argv);
}
