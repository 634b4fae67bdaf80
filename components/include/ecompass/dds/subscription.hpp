// Subscriptions: typed readers whose handlers receive valid samples of one type, run in Fast DDS's
// receive thread through one DataCallback (see data_callback.hpp for why, and its lock order).
// It replaces the take / valid_data loop each component spelled out per topic.
//
//   dds::Subscriptions subs;                   // before the Participant (outlives its readers)
//   dds::Participant p(...);
//   ... the state the handlers use ...
//   auto binding = subs.bind();                // after that state: unbinds before it goes away
//   subs.add(p, dds::specs::kRawMag, [&](const MagSample& m) { ... });
//   subs.add(p, dds::specs::kRawAccel, [&](const AccelSample& a, const SampleInfo& info) { ... });
//   std::lock_guard lock(subs.mutex());        // the component's own thread touching that state
//
// A handler may return bool: false stops taking from that reader for now (the rest stays in
// it), e.g. once --samples is reached. With `sensor_id`, the reader sees only that sensor's
// samples (a content-filtered topic, see Participant::sensor_topic).
#pragma once

#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <functional>
#include <mutex>
#include <string>
#include <type_traits>
#include <vector>

#include "ecompass/dds/data_callback.hpp"
#include "ecompass/dds/dds_error.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/topic_spec.hpp"
#include "ecompass/expected.hpp"

namespace ecompass::dds {

class Subscriptions {
 public:
  // Installs the dispatcher; add() readers after this.
  [[nodiscard]] DataCallback::Binding bind() {
    return on_data_.bind([this](eprosima::fastdds::dds::DataReader& r) { dispatch(r); });
  }

  // A reader of `spec` (its reader profile, or `qos`) whose valid samples go to `handler`.
  template <typename PubSub, typename Handler>
  eprosima::fastdds::dds::DataReader& add(Participant& p, const TopicSpec<PubSub>& spec,
                                          Handler handler, const std::string& sensor_id = "") {
    return add(p, spec, p.reader_qos(spec.reader_profile), std::move(handler), sensor_id);
  }
  template <typename PubSub, typename Handler>
  eprosima::fastdds::dds::DataReader& add(Participant& p, const TopicSpec<PubSub>& spec,
                                          const eprosima::fastdds::dds::DataReaderQos& qos,
                                          Handler handler, const std::string& sensor_id = "") {
    auto& topic = p.topic<PubSub>(spec.name);
    eprosima::fastdds::dds::TopicDescription& described =
        sensor_id.empty() ? static_cast<eprosima::fastdds::dds::TopicDescription&>(topic)
                          : p.sensor_topic(topic, sensor_id);
    {
      std::lock_guard<std::mutex> lock(on_data_.mutex());
      routes_.push_back({&described, take_loop<typename PubSub::type>(std::move(handler))});
    }
    return p.create_reader(described, qos, on_data_);
  }

  // As add(), for an input the component can do without: a reader that cannot be made (e.g.
  // DDS Security permissions written before its topic existed) is the error instead of a throw.
  template <typename PubSub, typename Handler>
  Expected<eprosima::fastdds::dds::DataReader*> add_optional(Participant& p,
                                                             const TopicSpec<PubSub>& spec,
                                                             Handler handler,
                                                             const std::string& sensor_id = "") {
    std::size_t routes = 0;
    {
      std::lock_guard<std::mutex> lock(on_data_.mutex());
      routes = routes_.size();
    }
    try {
      return &add(p, spec, std::move(handler), sensor_id);
    } catch (const DdsError& e) {
      // Its route, if add() got as far as adding one (set-up runs on one thread).
      std::lock_guard<std::mutex> lock(on_data_.mutex());
      routes_.erase(routes_.begin() + static_cast<std::ptrdiff_t>(routes), routes_.end());
      return Unexpected(e.what());
    }
  }

  // Held while a handler runs; lock it to touch the handlers' state from another thread (and
  // make no DataReader call while holding it: data_callback.hpp).
  std::mutex& mutex() { return on_data_.mutex(); }

 private:
  using Take = std::function<void(eprosima::fastdds::dds::DataReader&)>;
  struct Route {
    const eprosima::fastdds::dds::TopicDescription* topic;
    Take take;
  };

  template <typename Sample, typename Handler>
  static Take take_loop(Handler handler) {
    return [handler = std::move(handler)](eprosima::fastdds::dds::DataReader& r) mutable {
      Sample s;
      eprosima::fastdds::dds::SampleInfo info;
      while (r.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        if constexpr (std::is_invocable_v<Handler&, const Sample&,
                                          const eprosima::fastdds::dds::SampleInfo&>) {
          if constexpr (std::is_same_v<decltype(handler(s, info)), bool>) {
            if (!handler(s, info)) return;
          } else {
            handler(s, info);
          }
        } else if constexpr (std::is_same_v<decltype(handler(s)), bool>) {
          if (!handler(s)) return;
        } else {
          handler(s);
        }
      }
    };
  }

  // Runs under the DataCallback's mutex, as add() changes routes_ under it.
  void dispatch(eprosima::fastdds::dds::DataReader& r) {
    const auto* topic = r.get_topicdescription();
    for (auto& route : routes_) {
      if (route.topic == topic) {
        route.take(r);
        return;
      }
    }
  }

  DataCallback on_data_;
  std::vector<Route> routes_;
};

}  // namespace ecompass::dds
