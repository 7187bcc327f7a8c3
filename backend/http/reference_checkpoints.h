// The reference checkpoints shipped with segnav (models/checkpoints/*.pt), as GET /api/checkpoints
// rows: read once when the server starts, next to the ones training jobs register in the store.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace segnav::backend::http {

// One row per readable segnav checkpoint in `folder` (sorted by name): {"id": null, "job_id": null,
// "kind", "path" (absolute), "step", "metrics", "created_at" (the file's time)}. A file that is not
// a segnav checkpoint is skipped with a line on stderr naming it; a missing folder gives none.
// Each row also holds "camera": checkpoint_camera(path).
nlohmann::json read_reference_checkpoints(const std::string& folder);

// {"width", "height", "hfov_deg", "camera_height"} of the task a checkpoint was trained on, or
// null when it records none or cannot be read (the eval form fills width and height from it).
nlohmann::json checkpoint_camera(const std::string& path);

}  // namespace segnav::backend::http
