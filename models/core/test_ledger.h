// The test ledger: every evaluation of a checkpoint on test-split scenes is recorded (command,
// commit, date, result), and a second one is refused unless a reason is given, which is recorded
// with it. `test` reports a checkpoint once and never steers a choice; a card shows its ledger.
//
// Where a ledger lives:
//   - a shipped checkpoint (a file its folder's manifest.json lists): that entry's "test_ledger";
//   - any other checkpoint: <checkpoint>.test-ledger.json beside it.
// Torch-free.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/task/episode.h"

namespace segnav::models {

// Whether any episode lies in a test-split scene (sim::env::is_test_scene).
bool touches_test_split(const std::vector<sim::task::Episode>& episodes);
// Whether a scene list (a set such as "test:4", or scene ids) names a test-split scene.
bool touches_test_split(const std::string& scenes);

// The checkpoint's records, oldest first (an empty array when it was never evaluated on test).
nlohmann::json test_ledger(const std::string& checkpoint);
// The file that holds the checkpoint's ledger: its manifest.json, or its .test-ledger.json.
std::string test_ledger_file(const std::string& checkpoint);

// Throws segnav::Error when any of `checkpoints` was evaluated on test before and `again` (the
// reason for another evaluation) is empty; the message names the earlier record and --again.
void check_test_evaluation(const std::vector<std::string>& checkpoints, const std::string& again,
                           const std::string& again_flag = "--again");
// Appends {date, command, commit, result[, again]} to each checkpoint's ledger; a shipped one's
// card gets its "test ledger" section (written anew, or added at the card's end).
void record_test_evaluation(const std::vector<std::string>& checkpoints, const std::string& command,
                            const std::string& commit, const nlohmann::json& result, const std::string& again);

// What a ledger record keeps of an evaluation's JSON (sim::env::EvaluationResult::to_json): the
// episode count, the overall means and their intervals.
nlohmann::json evaluation_record(const nlohmann::json& evaluation, std::size_t episodes);

// The "test ledger" section of a card: one line per record.
std::string test_ledger_markdown(const nlohmann::json& records);

}  // namespace segnav::models
