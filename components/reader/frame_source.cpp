#include "frame_source.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <optional>
#include <thread>

#include "ecompass/sim/frame_generator.hpp"
#include "ecompass/sim/pacer.hpp"
#include "ecompass/transport/can_filter.hpp"
#include "ecompass/transport/candump.hpp"
#include "ecompass/transport/socketcan.hpp"

namespace ecompass::reader {

namespace {

class CanSource : public FrameSource {
 public:
  CanSource(transport::SocketCanReceiver receiver, std::string iface)
      : receiver_(std::move(receiver)), iface_(std::move(iface)) {}

  SourceResult next(std::vector<transport::CanFrame>& frames,
                    std::vector<transport::BusEvent>& events,
                    std::chrono::nanoseconds timeout) override {
    auto r = receiver_.receive(frames, events, timeout);
    switch (r.status) {
      case transport::ReceiveStatus::kOk:
        return {SourceStatus::kFrames, {}};
      case transport::ReceiveStatus::kTimeout:
        return {SourceStatus::kIdle, {}};
      case transport::ReceiveStatus::kInterfaceDown:
        return {SourceStatus::kInterfaceDown, {}};
      case transport::ReceiveStatus::kError:
        return {SourceStatus::kError, r.error};
    }
    return {SourceStatus::kError, "unknown receive status"};
  }
  std::string describe() const override { return "SocketCAN " + iface_; }
  void add_counters(component::Counters& c) const override {
    const auto s = receiver_.stats();
    c.emplace_back("can_frames", s.frames);
    c.emplace_back("can_fd_frames", s.fd_frames);
    c.emplace_back("can_error_frames", s.error_frames);
    c.emplace_back("kernel_drops", s.kernel_drops);
    c.emplace_back("reconnects", s.reconnects);
  }

 private:
  transport::SocketCanReceiver receiver_;
  std::string iface_;
};

class CandumpSource : public FrameSource {
 public:
  explicit CandumpSource(const CandumpSourceOptions& o)
      : options_(o), reader_(o.path), pacer_(o.speed) {}
  Expected<void> opened() const {
    if (!reader_.ok()) return Unexpected(reader_.open_error());
    return {};
  }
  // Returns within about `timeout` whatever the log holds (a long gap when paced, a run of
  // malformed lines), so the reader's loop sees a stop request within a second.
  SourceResult next(std::vector<transport::CanFrame>& frames, std::vector<transport::BusEvent>&,
                    std::chrono::nanoseconds timeout) override {
    const auto give_up = std::chrono::steady_clock::now() + timeout;
    batch_first_ = frames.size();
    batch_.clear();
    // Batches of up to 64 frames keep the publishing loop cheap when not paced. A batch holds
    // one record per stream: the decoder's verdict on it (refused(): take it back) must come
    // before the time rule meets the stream's next record.
    for (int i = 0; i < 64; ++i) {
      if (!pending_) {
        transport::CandumpRecord rec;
        const auto st = reader_.read_unchecked(rec, kLinesPerCall);
        report_new_diagnostics();
        if (st == transport::CandumpReadStatus::kBudget) break;
        if (st == transport::CandumpReadStatus::kEnd) return at_end(frames);
        pending_ = std::move(rec);
        admitted_ = false;
      }
      if (!admitted_) {
        if (stream_in_batch(*pending_)) break;
        admitted_ = reader_.admit(*pending_);
        report_new_diagnostics();
        if (!admitted_) {
          pending_.reset();
          continue;
        }
        if (options_.paced) warn_of_a_long_wait();
      }
      if (options_.paced) {
        const auto due = pacer_.due(pending_->frame.stamp_ns);
        if (due > give_up) {
          std::this_thread::sleep_until(give_up);
          break;
        }
        std::this_thread::sleep_until(due);
      }
      frames.push_back(pending_->frame);
      batch_.push_back(std::move(*pending_));
      pending_.reset();
      if (options_.paced) break;
    }
    return {frames.empty() ? SourceStatus::kIdle : SourceStatus::kFrames, {}};
  }
  void refused(std::size_t index) override {
    // The decoder refused it, so its stamp is untrusted: it must not set its stream's clock
    // (none of the stream's later records has met the rule yet: one per stream per batch).
    if (index >= batch_first_ && index - batch_first_ < batch_.size())
      reader_.take_back(batch_[index - batch_first_]);
  }
  std::string describe() const override {
    return "candump " + options_.path + (options_.paced ? " (paced)" : "");
  }
  void add_counters(component::Counters& c) const override {
    c.emplace_back("log_records", reader_.records());
    c.emplace_back("log_malformed", reader_.malformed());
    c.emplace_back("time_not_increasing", reader_.time_not_increasing());
  }
  std::uint64_t records_out_of_order() const override { return reader_.time_not_increasing(); }

 private:
  static constexpr std::size_t kLinesPerCall = 4096;
  bool stream_in_batch(const transport::CandumpRecord& r) const {
    return std::any_of(batch_.begin(), batch_.end(), [&](const transport::CandumpRecord& b) {
      return transport::same_stream(b, r);
    });
  }
  // The end of the log: the last frames, then the reading's fatal error or a mapped stream whose
  // time is broken (each said once, as an error the replay fails with), then the end.
  SourceResult at_end(const std::vector<transport::CanFrame>& frames) {
    if (!frames.empty()) return {SourceStatus::kFrames, {}};
    if (!end_checked_) {
      end_checked_ = true;
      if (!reader_.fatal_error().empty()) return {SourceStatus::kError, reader_.fatal_error()};
      const auto all = [](const std::string&, const transport::CanFrame&) { return true; };
      auto broken = reader_.time_order_error(options_.counts ? options_.counts : all);
      if (!broken.empty()) return {SourceStatus::kError, std::move(broken)};
    }
    return {SourceStatus::kEnd, {}};
  }
  // A paced replay waits out the log's own gaps: one of hours looked like a hang. Said when the
  // next frame is due more than 10 s from now.
  void warn_of_a_long_wait() {
    const auto wait = pacer_.due(pending_->frame.stamp_ns) - std::chrono::steady_clock::now();
    if (wait > std::chrono::seconds(10))
      spdlog::warn(
          "candump log: paced, line {}'s frame is due in {:.0f} s (a gap in the log); "
          "waiting (without --pace the log is replayed without its gaps)",
          reader_.lines_read(), std::chrono::duration<double>(wait).count());
  }
  // One warning for the first malformed line and one for the first dropped stamp (the counters
  // carry the totals).
  void report_new_diagnostics() {
    if (!malformed_reported_ && !reader_.errors().empty()) {
      malformed_reported_ = true;
      spdlog::warn("candump log: skipped malformed line {} (counter log_malformed)",
                   reader_.format_error(reader_.errors().front()));
    }
    if (!time_reported_ && reader_.first_time_not_increasing()) {
      time_reported_ = true;
      spdlog::warn("candump log: {}", reader_.format_error(*reader_.first_time_not_increasing()));
    }
  }

  CandumpSourceOptions options_;
  transport::CandumpReader reader_;
  sim::Pacer pacer_;
  std::optional<transport::CandumpRecord> pending_;  // read, not yet due (paced)
  std::vector<transport::CandumpRecord> batch_;      // the records of the last next()'s frames
  std::size_t batch_first_ = 0;                      // where they start in its `frames`
  bool malformed_reported_ = false;
  bool time_reported_ = false;
  bool end_checked_ = false;
  bool admitted_ = false;  // pending_ has met the time rule
};

class SimSource : public FrameSource {
 public:
  SimSource(sim::FrameGenerator gen, double speed)
      : gen_(std::move(gen)), speed_(speed), pacer_(speed) {}
  SourceResult next(std::vector<transport::CanFrame>& frames, std::vector<transport::BusEvent>&,
                    std::chrono::nanoseconds) override {
    auto f = gen_.next_frame();
    if (!f) return {SourceStatus::kEnd, {}};
    if (speed_ == 1.0) {
      // Real time: the frame is due at its stamp on the wall clock, so the stamp is the time it
      // goes out, as a kernel receive timestamp would be (and latency figures mean something).
      std::this_thread::sleep_until(std::chrono::system_clock::time_point(
          std::chrono::duration_cast<std::chrono::system_clock::duration>(
              std::chrono::nanoseconds(f->frame.stamp_ns))));
    } else if (speed_ > 0) {
      pacer_.wait_until_due(f->frame.stamp_ns);
    }
    frames.push_back(f->frame);
    return {SourceStatus::kFrames, {}};
  }
  std::string describe() const override { return "simulator"; }
  void add_counters(component::Counters& c) const override {
    c.emplace_back("sim_frames", gen_.frames_generated());
  }
  bool simulated() const override { return true; }

 private:
  sim::FrameGenerator gen_;
  double speed_;
  sim::Pacer pacer_;
};

}  // namespace

OpenedSource open_can_source(const CanSourceOptions& o) {
  transport::ReceiverOptions ro;
  ro.interface = o.interface;
  ro.fd_frames = o.fd;
  ro.receive_buffer_bytes = 8 << 20;  // zero loss at full bus load (tests/vm figure)
  auto parsed = transport::parse_can_filters(o.filters);
  if (!parsed) return Unexpected("--filter: " + parsed.error());
  ro.filters = *parsed;
  auto receiver = transport::SocketCanReceiver::open(ro);
  if (!receiver) return Unexpected(receiver.error());
  return std::unique_ptr<FrameSource>(
      std::make_unique<CanSource>(std::move(*receiver), o.interface));
}

OpenedSource open_candump_source(const CandumpSourceOptions& o) {
  auto src = std::make_unique<CandumpSource>(o);
  if (auto opened = src->opened(); !opened) return Unexpected(opened.error());
  return std::unique_ptr<FrameSource>(std::move(src));
}

OpenedSource open_sim_source(const SimSourceOptions& o) {
  try {
    auto created = o.dbc.empty()
                       ? sim::FrameGenerator::create_reference(o.params, o.fd)
                       : sim::FrameGenerator::create_from_files(o.params, o.dbc, o.mapping);
    if (!created) return Unexpected(created.error());
    return std::unique_ptr<FrameSource>(std::make_unique<SimSource>(std::move(*created), o.speed));
  } catch (const std::exception& e) {
    return Unexpected(e.what());
  }
}

}  // namespace ecompass::reader
