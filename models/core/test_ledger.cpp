#include "models/core/test_ledger.h"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "sims/core/atomic_file.h"
#include "sims/core/check.h"
#include "sims/core/marked_section.h"
#include "sims/env/scene_library.h"

namespace segnav::models {
namespace {

namespace fs = std::filesystem;
using ordered = nlohmann::ordered_json;  // the manifest keeps its key order

fs::path manifest_of(const std::string& checkpoint) { return fs::path(checkpoint).parent_path() / "manifest.json"; }

ordered read_json(const fs::path& file) {
  std::ifstream in(file);
  SEGNAV_CHECK(in.good(), "cannot read " + file.string());
  try {
    return ordered::parse(in);
  } catch (const std::exception& e) {
    throw Error(file.string() + " is not valid JSON: " + e.what());
  }
}

void write_json(const fs::path& file, const ordered& j) { write_file_atomically(file.string(), j.dump(2) + "\n"); }

// The manifest entry of a shipped checkpoint, or null.
ordered* manifest_entry(ordered& manifest, const std::string& checkpoint) {
  const std::string name = fs::path(checkpoint).filename().string();
  if (!manifest.contains("files")) return nullptr;
  for (auto& f : manifest["files"])
    if (f.value("file", std::string()) == name) return &f;
  return nullptr;
}

std::string sidecar_of(const std::string& checkpoint) { return checkpoint + ".test-ledger.json"; }

// A checkpoint's ledger, read once from the file that holds it: a shipped file's manifest (its
// entry's "test_ledger"), or the sidecar beside any other checkpoint.
struct Ledger {
  Ledger(const Ledger&) = delete;  // `entry` points into `doc`
  Ledger& operator=(const Ledger&) = delete;
  fs::path file;
  ordered doc;
  ordered* entry = nullptr;  // the manifest entry of a shipped file

  explicit Ledger(const std::string& checkpoint) {
    if (fs::is_regular_file(manifest_of(checkpoint))) {
      doc = read_json(manifest_of(checkpoint));
      entry = manifest_entry(doc, checkpoint);
      if (entry) {
        file = manifest_of(checkpoint);
        return;
      }
    }
    file = sidecar_of(checkpoint);
    doc = fs::is_regular_file(file) ? read_json(file)
                                    : ordered{{"checkpoint", fs::path(checkpoint).filename().string()},
                                              {"records", ordered::array()}};
  }
  // The records, created empty where the file has none yet.
  ordered& records() {
    auto& holder = entry ? *entry : doc;
    const char* key = entry ? "test_ledger" : "records";
    if (!holder.contains(key)) holder[key] = ordered::array();
    return holder[key];
  }
  nlohmann::json records_json() { return nlohmann::json::parse(records().dump()); }
  void save() { write_json(file, doc); }
};

std::string today_utc() {
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

}  // namespace

bool touches_test_split(const std::vector<sim::task::Episode>& episodes) {
  for (const auto& e : episodes)
    if (sim::env::is_test_scene(e.scene_id)) return true;
  return false;
}

bool touches_test_split(const std::string& scenes) {
  if (sim::env::is_scene_set(scenes)) {
    for (const auto& id : sim::env::scene_ids(sim::env::scene_set(scenes)))
      if (sim::env::is_test_scene(id)) return true;
    return false;
  }
  return sim::env::is_test_scene(scenes);
}

std::string test_ledger_file(const std::string& checkpoint) { return Ledger(checkpoint).file.string(); }

nlohmann::json test_ledger(const std::string& checkpoint) { return Ledger(checkpoint).records_json(); }

void check_test_evaluation(const std::vector<std::string>& checkpoints, const std::string& again,
                           const std::string& again_flag) {
  if (!again.empty()) return;
  for (const auto& checkpoint : checkpoints) {
    if (checkpoint.empty()) continue;
    Ledger ledger(checkpoint);
    const auto records = ledger.records_json();
    if (records.empty()) continue;
    const auto& last = records.back();
    throw Error(checkpoint + " was evaluated on the test split already (" + std::to_string(records.size()) +
                " record" + (records.size() > 1 ? "s" : "") + " in " + ledger.file.string() + "; the last on " +
                last.value("date", std::string("?")) + ": " + last.value("command", std::string("?")) +
                "); test reports a checkpoint once. Choose on val-select, or give " + again_flag +
                " \"REASON\" to evaluate it again with the reason recorded");
  }
}

nlohmann::json evaluation_record(const nlohmann::json& evaluation, std::size_t episodes) {
  return {{"episodes", episodes},
          {"overall", evaluation.value("overall", nlohmann::json())},
          {"intervals", evaluation.value("intervals", nlohmann::json())}};
}

std::string test_ledger_markdown(const nlohmann::json& records) {
  std::string md = "**Test ledger** (every evaluation on the test split, written by the command that ran it):\n\n";
  if (records.empty()) return md + "- none\n";
  for (const auto& r : records) {
    if (r.value("source", std::string()) == "card") {  // tested before the ledger began
      md += "- " + r.value("date", std::string("?")) + ": the test evaluation this card reports (recorded from the card "
            "when the ledger began)\n";
      continue;
    }
    md += "- " + r.value("date", std::string("?")) + ", commit " + r.value("commit", std::string("?")) + ": `" +
          r.value("command", std::string("?")) + "`";
    if (r.contains("result")) md += " → " + r["result"].dump();
    if (r.contains("again")) md += " (again: " + r["again"].get<std::string>() + ")";
    md += "\n";
  }
  return md;
}

void record_test_evaluation(const std::vector<std::string>& checkpoints, const std::string& command,
                            const std::string& commit, const nlohmann::json& result, const std::string& again) {
  ordered record = {{"date", today_utc()}, {"command", command}, {"commit", commit},
                    {"result", ordered::parse(result.dump())}};
  if (!again.empty()) record["again"] = again;
  for (const auto& checkpoint : checkpoints) {
    if (checkpoint.empty()) continue;
    Ledger ledger(checkpoint);
    ledger.records().push_back(record);
    ledger.save();
    if (!ledger.entry || !ledger.entry->contains("card")) continue;
    // A shipped file's card shows its ledger in a section of its own.
    const auto card = fs::path(checkpoint).parent_path() / (*ledger.entry)["card"].get<std::string>();
    if (!fs::is_regular_file(card)) continue;
    std::ifstream in(card);
    const std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (body.find("<!-- segnav test ledger: begin -->") == std::string::npos)
      std::ofstream(card, std::ios::app) << "\n<!-- segnav test ledger: begin -->\n<!-- segnav test ledger: end -->\n";
    replace_marked_section(card.string(), "test ledger", test_ledger_markdown(ledger.records_json()));
  }
}

}  // namespace segnav::models
