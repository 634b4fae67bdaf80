#include "ecompass/sim/frame_generator.hpp"

#include <utility>

#include "ecompass/data_dir.hpp"

namespace ecompass::sim {
namespace {

transport::SensorKind to_transport(SensorKind kind) {
  switch (kind) {
    case SensorKind::kAccel:
      return transport::SensorKind::kAccel;
    case SensorKind::kGyro:
      return transport::SensorKind::kGyro;
    case SensorKind::kMag:
      break;
  }
  return transport::SensorKind::kMag;
}

SensorKind from_transport(transport::SensorKind kind) {
  switch (kind) {
    case transport::SensorKind::kAccel:
      return SensorKind::kAccel;
    case transport::SensorKind::kGyro:
      return SensorKind::kGyro;
    case transport::SensorKind::kMag:
      break;
  }
  return SensorKind::kMag;
}

double rate_of(const SimParams& p, SensorKind kind) {
  switch (kind) {
    case SensorKind::kAccel:
      return p.accel_rate_hz;
    case SensorKind::kGyro:
      return p.gyro_rate_hz;
    case SensorKind::kMag:
      break;
  }
  return p.mag_rate_hz;
}

std::string reference_can_dir() {
  return data_dir("can", ECOMPASS_CAN_DIR, "ecompass_module_classic.dbc");
}

}  // namespace

std::string reference_dbc_path(bool fd) {
  return reference_can_dir() + (fd ? "/ecompass_module_fd.dbc" : "/ecompass_module_classic.dbc");
}

std::string reference_mapping_path(bool fd) {
  return reference_can_dir() + (fd ? "/ecompass_module_fd.yaml" : "/ecompass_module_classic.yaml");
}

FrameGenerator::FrameGenerator(const SimParams& params, transport::SampleEncoder encoder,
                               std::vector<Route> routes)
    : samples_(params), encoder_(std::move(encoder)), routes_(std::move(routes)) {
  for (const auto& r : routes_) message_names_.push_back(r.message);
}

FrameGenerator::CreateResult FrameGenerator::create(const SimParams& params,
                                                    const transport::DbcDatabase& dbc,
                                                    const transport::Mapping& mapping) {
  auto encoder = transport::SampleEncoder::create(dbc, mapping);
  if (!encoder) return Unexpected(encoder.error());
  std::vector<Route> routes;
  for (const auto& name : encoder->message_names()) {
    Route route{name, {}};
    for (auto kind : encoder->sensors_of(name)) {
      route.sensors.push_back(from_transport(kind));
    }
    if (route.sensors.empty()) continue;
    // Sensors sharing a frame are sampled together: they need one rate.
    for (auto kind : route.sensors) {
      if (rate_of(params, kind) != rate_of(params, route.sensors.front())) {
        return Unexpected("message " + name + " carries " + sensor_name(route.sensors.front()) +
                          " and " + sensor_name(kind) +
                          " sampled together: their rates must be equal (" +
                          std::to_string(rate_of(params, route.sensors.front())) + " Hz vs " +
                          std::to_string(rate_of(params, kind)) + " Hz)");
      }
    }
    routes.push_back(std::move(route));
  }
  if (routes.empty()) return Unexpected("the mapping carries no sensor the simulator produces");
  try {
    return FrameGenerator(params, std::move(*encoder), std::move(routes));
  } catch (const std::exception& e) {
    return Unexpected(e.what());
  }
}

FrameGenerator::CreateResult FrameGenerator::create_from_files(const SimParams& params,
                                                               const std::string& dbc_path,
                                                               const std::string& mapping_path) {
  auto dbc = transport::load_dbc(dbc_path);
  if (!dbc) return Unexpected(dbc.error());
  auto mapping = transport::load_mapping(mapping_path);
  if (!mapping) return Unexpected(mapping.error());
  auto created = create(params, *dbc, *mapping);
  if (!created) return Unexpected(mapping_path + " with " + dbc_path + ": " + created.error());
  return created;
}

FrameGenerator::CreateResult FrameGenerator::create_reference(const SimParams& params, bool fd) {
  return create_from_files(params, reference_dbc_path(fd), reference_mapping_path(fd));
}

void FrameGenerator::fill() {
  while (pending_.empty()) {
    const auto stamp = samples_.next_stamp_ns();
    if (!stamp) return;
    // Every sample of this instant (at most one per sensor).
    std::optional<SensorSample> now[3];
    while (samples_.next_stamp_ns() == stamp) {
      auto s = samples_.next_sample();
      now[static_cast<int>(s->kind)] = *s;
    }
    for (const auto& route : routes_) {
      // A message goes out when its sensors have sampled (they share one rate).
      if (!now[static_cast<int>(route.sensors.front())]) continue;
      transport::BodyValues values;
      SimFrame out;
      out.message = route.message;
      for (auto kind : route.sensors) {
        const auto& s = now[static_cast<int>(kind)];
        if (!s) continue;
        out.samples.push_back(*s);
        switch (to_transport(kind)) {
          case transport::SensorKind::kMag:
            values.mag = s->value;
            break;
          case transport::SensorKind::kAccel:
            values.accel = s->value;
            break;
          case transport::SensorKind::kGyro:
            values.gyro = s->value;
            break;
        }
      }
      out.frame = encoder_.encode(route.message, values, *stamp);
      pending_.push_back(std::move(out));
    }
  }
}

std::optional<SimFrame> FrameGenerator::next_frame() {
  fill();
  if (pending_.empty()) return std::nullopt;
  SimFrame f = std::move(pending_.front());
  pending_.pop_front();
  ++frames_generated_;
  return f;
}

}  // namespace ecompass::sim
