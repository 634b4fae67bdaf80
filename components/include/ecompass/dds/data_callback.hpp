// Runs a component's sample handler directly in Fast DDS's receive thread whenever one of the
// readers it is attached to has data. Why not a WaitSet: every sample would then cost one more
// thread hand-off (wake the user thread, put it back to sleep), and on these machines a thread
// wake-up costs more CPU than decoding, filtering and re-publishing the sample together
// (tests/bench/bench_pipeline measures both shapes).
//
// One mutex serialises the handler with the component's own thread (periodic work such as
// staleness checks and status reports locks `mutex()`), so state needs no other locking. Lock
// order: Fast DDS calls the handler holding that reader's own lock, and several receive threads
// (shared memory, each UDP port) may call at once. So the handler touches only the reader it is
// given, and the component's thread makes no DataReader call (take, get_*_status) while it
// holds `mutex()`; either would deadlock against another thread's reader lock. Writing is fine.
//
// Order: bind() first, then create the readers with Participant::create_reader(topic, qos,
// callback), which refuses a callback that is not bound. So no sample can arrive before there is
// a handler to notice it (a durable sample such as the calibration arrives once). The handler
// tells the readers apart by topic (reader.get_topicdescription()). Readers are not created
// disabled and enabled later: with DDS Security, Fast DDS 2.9 intermittently never matched
// readers enabled after creation (3 of 23 secured pipeline runs, 0 of 16 created enabled).
// The returned Binding uninstalls the handler, waiting for a running call, before the state the
// handler refers to goes away. Declare the DataCallback before the Participant (it must outlive
// the readers) and the Binding after the state it uses.
#pragma once

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <functional>
#include <mutex>

namespace ecompass::dds {

class DataCallback : public eprosima::fastdds::dds::DataReaderListener {
 public:
  class Binding {
   public:
    explicit Binding(DataCallback* owner) : owner_(owner) {}
    Binding(Binding&& other) noexcept : owner_(other.owner_) { other.owner_ = nullptr; }
    Binding(const Binding&) = delete;
    Binding& operator=(const Binding&) = delete;
    Binding& operator=(Binding&&) = delete;
    ~Binding() { unbind(); }
    // Uninstalls the handler now (waits for a running call); later data is left in the readers.
    void unbind() {
      if (owner_ == nullptr) return;
      std::lock_guard<std::mutex> lock(owner_->mutex_);
      owner_->handler_ = nullptr;
      owner_ = nullptr;
    }

   private:
    DataCallback* owner_;
  };

  using Handler = std::function<void(eprosima::fastdds::dds::DataReader& reader)>;
  // Installs `handler`; create the readers after this.
  [[nodiscard]] Binding bind(Handler handler) {
    std::lock_guard<std::mutex> lock(mutex_);
    handler_ = std::move(handler);
    return Binding(this);
  }

  // A handler is installed (bind() called, not yet unbound).
  bool bound() {
    std::lock_guard<std::mutex> lock(mutex_);
    return static_cast<bool>(handler_);
  }

  // Held while the handler runs; lock it to touch the handler's state from another thread.
  std::mutex& mutex() { return mutex_; }

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (handler_) handler_(*reader);
  }

 private:
  std::mutex mutex_;
  Handler handler_;
};

}  // namespace ecompass::dds
