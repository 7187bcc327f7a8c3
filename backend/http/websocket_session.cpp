#include "backend/http/websocket_session.h"

#include <algorithm>

namespace segnav::backend::http {

void App::broadcast_text(std::int64_t job, const std::string& text) {
  const auto it = viewers.find(job);
  if (it == viewers.end()) return;
  const auto shared = std::make_shared<const std::string>(text);
  for (auto& w : it->second)
    if (auto s = w.lock()) s->send_text(shared);
}

void App::broadcast_frame(std::int64_t job, std::shared_ptr<const std::string> frame) {
  const auto it = viewers.find(job);
  if (it == viewers.end()) return;
  for (auto& w : it->second)
    if (auto s = w.lock()) s->send_frame(frame);
}

int App::viewer_count(std::int64_t job) {
  auto& list = viewers[job];
  list.erase(std::remove_if(list.begin(), list.end(), [](const auto& w) { return w.expired(); }), list.end());
  return static_cast<int>(list.size());
}

}  // namespace segnav::backend::http
