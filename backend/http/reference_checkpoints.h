// The reference checkpoints shipped with segnav (models/checkpoints/*.pt), as GET /api/checkpoints
// rows: read once when the server starts, next to the ones training jobs register in the store.
#pragma once

#include <nlohmann/json.hpp>
#include <map>
#include <string>

namespace segnav::backend::http {

// One row per readable segnav checkpoint in `folder` (sorted by name): {"id": null, "job_id": null,
// "kind", "path" (absolute), "step", "metrics", "created_at" (the file's time)}. A file that is not
// a segnav checkpoint is skipped with a line on stderr naming it; a missing folder gives none.
// Each row also holds "camera": checkpoint_camera(path), and what the folder's manifest.json says
// of the file: "role" (reference | table-row | seed; "unlisted" when the manifest does not name it
// or there is none), "method" and "card" (absolute path; null when unlisted). Rows come reference
// files first, then table rows, seeds and unlisted files, by name within each. A malformed
// manifest is ignored with a line on stderr naming the problem.
nlohmann::json read_reference_checkpoints(const std::string& folder);

// models/checkpoints/manifest.json's entries by file name. Throws segnav::Error naming the file
// and the entry: not JSON, no "files" list, an entry without "file", a role other than reference,
// table-row or seed, a file listed twice. A folder without a manifest gives none.
std::map<std::string, nlohmann::json> read_checkpoint_manifest(const std::string& folder);

// {"width", "height", "hfov_deg", "camera_height"} of the task a checkpoint was trained on, or
// null when it records none or cannot be read (the eval form fills width and height from it).
nlohmann::json checkpoint_camera(const std::string& path);

}  // namespace segnav::backend::http
