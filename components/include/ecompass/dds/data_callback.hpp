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
// Readers made with Participant::create_reader(topic, qos, callback) start disabled and are
// attached here; `bind()` installs the handler and then enables them, so no sample can arrive
// before there is a handler to notice it (a durable sample such as the calibration arrives once).
// The returned Binding uninstalls the handler, waiting for a running call, before the state the
// handler refers to goes away. Declare the DataCallback before the Participant (it must outlive
// the readers) and the Binding after the state it uses.
#pragma once

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/topic/TopicDescription.hpp>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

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
  // Installs `handler`, then enables the attached readers (throws std::runtime_error naming the
  // topic when one cannot be enabled; the handler is uninstalled again then).
  [[nodiscard]] Binding bind(Handler handler) {
    Binding binding(this);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      handler_ = std::move(handler);
    }
    // Outside the lock: enabling starts matching, and Fast DDS may deliver at once.
    for (auto* reader : disabled_readers_) {
      if (reader->enable() != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        throw std::runtime_error("cannot enable DataReader on " + reader->get_topicdescription()->get_name());
      }
    }
    disabled_readers_.clear();
    return binding;
  }

  // A reader created disabled with this callback as its listener; bind() enables it.
  void attach(eprosima::fastdds::dds::DataReader& reader) { disabled_readers_.push_back(&reader); }

  // Held while the handler runs; lock it to touch the handler's state from another thread.
  std::mutex& mutex() { return mutex_; }

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (handler_) handler_(*reader);
  }

 private:
  std::mutex mutex_;
  Handler handler_;
  std::vector<eprosima::fastdds::dds::DataReader*> disabled_readers_;
};

}  // namespace ecompass::dds
