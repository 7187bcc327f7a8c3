// A file's content as a short fingerprint (64-bit FNV-1a over its bytes, as 16 hex digits): what a
// run cache keys on so that a changed file under the same name is not taken for the old one. Not
// cryptographic.
#pragma once

#include <string>

namespace segnav {

// Throws segnav::Error naming the file when it cannot be read.
std::string file_content_hash(const std::string& path);

}  // namespace segnav
