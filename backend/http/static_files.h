// Static files of the dashboard, safely: targets are percent-decoded once, and anything that
// could leave the web root (.., encoded %2e%2e, backslashes, NUL, symlinks pointing outside)
// resolves to nothing, which the server answers with 404.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

namespace segnav::backend::http {

// nullopt for malformed escapes ("%zz", a truncated "%4"). `form`: '+' means space (queries).
std::optional<std::string> percent_decode(std::string_view text, bool form = false);

// The file under `root` that `path` (already decoded, starting with '/') names; "/" is
// index.html. nullopt when it does not exist or is not inside root.
std::optional<std::filesystem::path> resolve_static_path(const std::string& root, const std::string& path);

std::string mime_type(const std::filesystem::path& file);

}  // namespace segnav::backend::http
