// Where a result came from: the command line that made it and the source's commit, for captions
// of exported tables and figures.
#pragma once

#include <string>

namespace segnav::backend::cli {

// "segnav experiment lstde --world houses", as main() was given it (empty before it was set).
const std::string& command_line();
void set_command_line(int argc, char** argv);
// The source tree's commit ("a1b2c3d", with "+changes" when tracked files differ from it), or
// "unknown" outside a git checkout.
std::string source_commit();

}  // namespace segnav::backend::cli
