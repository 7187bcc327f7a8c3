// Generated sections of a hand-written file (a results page's tables): the text between
// "<!-- segnav NAME: begin -->" and "<!-- segnav NAME: end -->" is replaced whole, so a command
// that produced the numbers also writes them, and the rest of the file is left as it is.
#pragma once

#include <string>

namespace segnav {

// Replaces the section `name` of the file at `path` with `text` (written through a temporary file
// and a rename). Throws segnav::Error naming the file and the missing marker.
void replace_marked_section(const std::string& path, const std::string& name, const std::string& text);

}  // namespace segnav
