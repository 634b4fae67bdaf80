// SensorTable: the per-sensor state of a process that serves several sensor modules (one
// calibrator or fusion for every module on the domain): one slot per sensor_id, made on the
// sensor's first sample. Any DDS application may write the topics when DDS Security is off, so
// the ids are input like any other: a sample of a sensor this process does not serve
// (--sensor-id names another), with an id the process refuses (empty, over-long, or what the
// component cannot use, e.g. in a file name), or beyond the table's capacity is dropped and
// counted, never given state of its own. No DDS here; the caller serialises access.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>

namespace ecompass::dds {

struct SensorTableCounters {
  std::uint64_t other_sensor = 0;     // samples of a sensor this process does not serve
  std::uint64_t bad_sensor_id = 0;    // samples whose sensor_id is refused
  std::uint64_t sensors_refused = 0;  // samples of a new sensor beyond max_sensors
};

// An id that can also name a file (the calibrator keeps a state file per sensor): letters,
// digits, '.', '_' and '-', not starting with '.', 1 to 32 bytes. The calibrator refuses other
// ids, so the reader and the demo refuse to publish under one (saying kFileSafeSensorIdRule).
inline constexpr const char* kFileSafeSensorIdRule =
    "1-32 letters, digits, '.', '_' or '-', not starting with '.'";
inline bool file_safe_sensor_id(std::string_view id) {
  if (id.empty() || id.size() > 32 || id.front() == '.') return false;
  for (const char c : id) {
    const bool alnum = (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
    if (!alnum && c != '.' && c != '_' && c != '-') return false;
  }
  return true;
}

template <typename Slot>
class SensorTable {
 public:
  using Factory = std::function<std::unique_ptr<Slot>(const std::string& sensor_id)>;
  using Validator = std::function<bool(std::string_view sensor_id)>;

  // `only`: the one sensor served (empty: every sensor). `valid`: which ids are usable (default:
  // 1 to 32 bytes of printable ASCII).
  SensorTable(std::string only, std::size_t max_sensors, Factory make, Validator valid = {})
      : only_(std::move(only)),
        max_(max_sensors),
        make_(std::move(make)),
        valid_(valid ? std::move(valid) : Validator(printable_id)) {}

  // The slot of `sensor_id`, made now if new; nullptr (counted) when the id is not served.
  Slot* get(std::string_view sensor_id) {
    if (auto it = slots_.find(sensor_id); it != slots_.end()) return it->second.get();
    if (!only_.empty() && sensor_id != only_) return ++counters_.other_sensor, nullptr;
    if (!valid_(sensor_id)) return ++counters_.bad_sensor_id, nullptr;
    if (slots_.size() >= max_) return ++counters_.sensors_refused, nullptr;
    const std::string id(sensor_id);
    return slots_.emplace(id, make_(id)).first->second.get();
  }
  // The slot of `sensor_id` if it exists.
  Slot* find(std::string_view sensor_id) {
    auto it = slots_.find(sensor_id);
    return it == slots_.end() ? nullptr : it->second.get();
  }
  template <typename Fn>
  void for_each(Fn&& fn) {
    for (auto& [id, slot] : slots_) fn(id, *slot);
  }
  std::size_t size() const { return slots_.size(); }
  const std::string& only() const { return only_; }
  const SensorTableCounters& counters() const { return counters_; }

  static bool printable_id(std::string_view id) {
    if (id.empty() || id.size() > 32) return false;
    for (const char c : id) {
      if (c < 0x21 || c > 0x7e) return false;
    }
    return true;
  }

 private:
  std::string only_;
  std::size_t max_;
  Factory make_;
  Validator valid_;
  std::map<std::string, std::unique_ptr<Slot>, std::less<>> slots_;
  SensorTableCounters counters_;
};

}  // namespace ecompass::dds
