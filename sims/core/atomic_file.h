// Replacing a file so that a reader (or a crash) never sees half of it: the bytes go to a
// temporary file beside it, which is synced, renamed over the target, and the folder synced so the
// rename itself survives a power cut. Every file segnav writes that another process may read while
// it is written (checkpoints, dataset shards and indexes, episode files, results-page sections) goes
// through here.
#pragma once

#include <functional>
#include <string>

namespace segnav {

// Writes `bytes` to `path` atomically, creating its folder. The temporary file is removed on any
// failure, which throws segnav::Error naming the file and the cause; `before_rename` (tests) runs
// after the sync, before the rename.
void write_file_atomically(const std::string& path, const std::string& bytes,
                           const std::function<void()>& before_rename = {});

}  // namespace segnav
