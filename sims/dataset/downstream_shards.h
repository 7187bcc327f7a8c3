// Private to sims/dataset: the downstream generator's shard writer.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/dataset/downstream_data.h"

namespace segnav::sim::dataset::detail {

// RGB frames one sample of a kind holds: pose 2, geometry 1, motion 4.
int frames_per_sample(DownstreamKind kind);
// Camera poses one sample holds: pose 2, geometry 1, motion 5.
int poses_per_sample(DownstreamKind kind);

// Buffers samples and writes full shards as they fill; index.json is written by finish().
class DownstreamShardWriter {
 public:
  DownstreamShardWriter(const DownstreamRequest& request, std::string dir);
  void add(DownstreamSample sample);
  void finish();

 private:
  void flush();

  DownstreamRequest request_;
  std::string dir_;
  std::vector<DownstreamSample> pending_;
  nlohmann::json shards_ = nlohmann::json::array();
  int count_ = 0;
};

}  // namespace segnav::sim::dataset::detail
