// One viewer of one job's live stream (/ws/jobs/{id}). Text messages are never dropped; frames
// beyond the queue cap drop the oldest queued frame, so a slow viewer costs only itself.
#pragma once

#include <deque>

#include "backend/http/server_app.h"

namespace segnav::backend::http {

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(App& app, tcp::socket socket, std::int64_t job) : app_(app), ws_(std::move(socket)), job_(job) {}

  void start(Request req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(64 << 10);
    ws_.async_accept(req, beast::bind_front_handler(&WebSocketSession::on_accept, shared_from_this()));
  }

  void send_text(std::shared_ptr<const std::string> text) { enqueue({std::move(text), false}); }
  void send_frame(std::shared_ptr<const std::string> frame) {
    std::size_t frames = 0;
    for (std::size_t i = 1; i < queue_.size(); ++i) frames += queue_[i].binary;
    if (frames >= app_.config.viewer_frame_queue) {
      for (std::size_t i = 1; i < queue_.size(); ++i)
        if (queue_[i].binary) {
          queued_bytes_ -= queue_[i].data->size();
          queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(i));
          ++dropped_;
          break;
        }
    }
    enqueue({std::move(frame), true});
  }

 private:
  struct Message {
    std::shared_ptr<const std::string> data;
    bool binary;
  };

  void on_accept(beast::error_code ec) {
    if (ec) return;
    app_.viewers[job_].push_back(weak_from_this());
    const auto job = app_.supervisor->job(job_);
    if (job) send_text(std::make_shared<const std::string>(nlohmann::json{{"type", "hello"}, {"job", job->to_json()}}.dump()));
    read();
  }

  void read() {
    ws_.async_read(read_buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;  // closed: the hub forgets expired sessions
      self->read_buffer_.consume(self->read_buffer_.size());
      self->read();
    });
  }

  void enqueue(Message m) {
    queued_bytes_ += m.data->size();
    // A viewer that has not read 64 MiB of metrics is gone for practical purposes.
    if (queued_bytes_ > (64u << 20)) {
      beast::get_lowest_layer(ws_).close();
      return;
    }
    queue_.push_back(std::move(m));
    if (queue_.size() == 1) write();
  }

  void write() {
    ws_.binary(queue_.front().binary);
    ws_.async_write(asio::buffer(*queue_.front().data), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;
      self->queued_bytes_ -= self->queue_.front().data->size();
      self->queue_.pop_front();
      if (!self->queue_.empty()) self->write();
    });
  }

  App& app_;
  websocket::stream<beast::tcp_stream> ws_;
  std::int64_t job_;
  beast::flat_buffer read_buffer_;
  std::deque<Message> queue_;
  std::size_t queued_bytes_ = 0;
  std::size_t dropped_ = 0;
};

}  // namespace segnav::backend::http
