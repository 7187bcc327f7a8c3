#include "backend/jobs/job_request.h"

#include <filesystem>

#include "backend/jobs/job_episodes.h"

namespace segnav::backend::jobs {

nlohmann::json resolve_file_field(const nlohmann::json& field, nlohmann::json value, const std::string& data_dir) {
  const std::string where = field.value("path", "");
  if (where.empty()) return value;
  const std::string key = field["name"];
  const auto one = [&](const nlohmann::json& v) -> nlohmann::json {
    const std::string file = v.get<std::string>();
    if (where == "server") return server_path(v, key.c_str());
    if (file.empty()) return file;
    if (where == "episodes") return data_episodes_file(data_dir, file, key);
    SEGNAV_ASSERT(where == "data");
    SEGNAV_CHECK(file.find("..") == std::string::npos, key + " must not contain '..'");
    return (std::filesystem::path(data_dir) / file).string();
  };
  if (!value.is_array()) return one(value);
  for (auto& item : value) item = one(item);
  return value;
}

}  // namespace segnav::backend::jobs
