#include "backend/jobs/events.h"

namespace segnav::backend::jobs {

std::string encode_event(EventType type, const std::string& payload) {
  const auto n = static_cast<std::uint32_t>(payload.size() + 1);
  std::string out;
  out.reserve(payload.size() + 5);
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((n >> (8 * i)) & 0xFF));
  out.push_back(static_cast<char>(type));
  out += payload;
  return out;
}

std::optional<Event> EventDecoder::next() {
  if (broken_ || buffer_.size() - offset_ < 4) return std::nullopt;
  std::uint32_t n = 0;
  for (int i = 0; i < 4; ++i) n |= static_cast<std::uint32_t>(static_cast<unsigned char>(buffer_[offset_ + i])) << (8 * i);
  if (n == 0 || n > kMaxEventBytes) {
    broken_ = true;
    return std::nullopt;
  }
  if (buffer_.size() - offset_ < 4 + n) return std::nullopt;
  Event e{static_cast<EventType>(buffer_[offset_ + 4]), buffer_.substr(offset_ + 5, n - 1)};
  offset_ += 4 + n;
  if (offset_ > (1u << 20) || offset_ == buffer_.size()) {
    buffer_.erase(0, offset_);
    offset_ = 0;
  }
  return e;
}

}  // namespace segnav::backend::jobs
