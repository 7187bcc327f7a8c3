#include "models/core/checkpoint.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "sims/core/atomic_file.h"
#include "sims/core/check.h"

namespace segnav::models {
namespace {

nlohmann::json meta_json(const CheckpointMeta& m) {
  return {{"segnav_checkpoint", m.format}, {"model", m.model}, {"step", m.step},
          {"updates", m.updates},         {"config", m.config}, {"metrics", m.metrics}};
}

CheckpointMeta check_meta(torch::serialize::InputArchive& archive, const std::string& path,
                          const std::string& expected_model) {
  c10::IValue value;
  SEGNAV_CHECK(archive.try_read("segnav_meta", value) && value.isString(),
               path + ": not a segnav checkpoint (no segnav_meta record)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(value.toStringRef());
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": damaged checkpoint metadata (" + e.what() + ")");
  }
  CheckpointMeta m;
  m.format = j.value("segnav_checkpoint", 0);
  m.model = j.value("model", "");
  SEGNAV_CHECK(m.format >= 1 && m.format <= kCheckpointFormat,
               path + ": checkpoint format " + std::to_string(m.format) + " is newer than this segnav reads (" +
                   std::to_string(kCheckpointFormat) + "); update segnav");
  SEGNAV_CHECK(expected_model.empty() || m.model == expected_model,
               path + ": a '" + m.model + "' checkpoint, but a '" + expected_model + "' one is needed");
  m.step = j.value("step", 0LL);
  m.updates = j.value("updates", 0LL);
  m.config = j.value("config", nlohmann::json::object());
  m.metrics = j.value("metrics", nlohmann::json::object());
  return m;
}

torch::serialize::InputArchive open_archive(const std::string& path) {
  SEGNAV_CHECK(std::filesystem::is_regular_file(path), path + ": no such checkpoint");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path, torch::kCPU);
  } catch (const c10::Error& e) {
    throw Error(path + ": not a readable checkpoint (" + std::string(e.what_without_backtrace()) + ")");
  }
  return archive;
}

}  // namespace

void save_checkpoint(const std::string& path, const CheckpointMeta& meta, torch::nn::Module& model,
                     torch::optim::Optimizer* optimizer) {
  torch::serialize::OutputArchive archive, model_archive;
  archive.write("segnav_meta", c10::IValue(meta_json(meta).dump()));
  model.save(model_archive);
  archive.write("model", model_archive);
  if (optimizer) {
    torch::serialize::OutputArchive opt_archive;
    optimizer->save(opt_archive);
    archive.write("optimizer", opt_archive);
  }
  std::ostringstream out;
  archive.save_to(out);
  write_file_atomically(path, out.str());
}

nlohmann::json checkpoint_task(const std::string& path) {
  const auto meta = read_checkpoint_meta(path, "");
  return meta.config.is_object() && meta.config.contains("task") ? meta.config["task"] : nlohmann::json();
}

std::string save_latest_checkpoint(const std::string& out_dir, const CheckpointMeta& meta, torch::nn::Module& model,
                                   torch::optim::Optimizer* optimizer) {
  std::filesystem::create_directories(out_dir);
  const auto path = (std::filesystem::path(out_dir) / "latest.pt").string();
  save_checkpoint(path, meta, model, optimizer);
  return path;
}

CheckpointMeta read_checkpoint_meta(const std::string& path, const std::string& expected_model) {
  auto archive = open_archive(path);
  return check_meta(archive, path, expected_model);
}

CheckpointMeta load_checkpoint(const std::string& path, const std::string& expected_model, torch::nn::Module& model,
                               torch::optim::Optimizer* optimizer) {
  auto archive = open_archive(path);
  auto meta = check_meta(archive, path, expected_model);
  try {
    torch::serialize::InputArchive model_archive;
    archive.read("model", model_archive);
    model.load(model_archive);
    if (optimizer) {
      torch::serialize::InputArchive opt_archive;
      if (archive.try_read("optimizer", opt_archive)) optimizer->load(opt_archive);
    }
  } catch (const c10::Error& e) {
    throw Error(path + ": the checkpoint does not fit this model's config (" +
                std::string(e.what_without_backtrace()).substr(0, 300) + ")");
  }
  return meta;
}

void export_checkpoint(const std::string& checkpoint, const std::string& out, const std::string& model,
                       torch::nn::Module& net) {
  auto meta = load_checkpoint(checkpoint, model, net, nullptr);
  meta.metrics["exported_from"] = checkpoint;
  save_checkpoint(out, meta, net, nullptr);
}

}  // namespace segnav::models
