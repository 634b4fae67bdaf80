#include "ecompass/transport/imu_grouping.hpp"

namespace ecompass::transport {

void group_imu_samples(const std::vector<SensorSample>& samples, std::vector<ImuGroup>& out) {
  out.clear();
  for (const SensorSample& s : samples) {
    if (s.kind == SensorKind::kMag) continue;
    const bool accel = s.kind == SensorKind::kAccel;
    ImuGroup* group = nullptr;
    for (ImuGroup& g : out) {
      const SensorSample* slot = accel ? g.accel : g.gyro;
      if (g.sensor_id == s.sensor_id && g.stamp_ns == s.stamp_ns && slot == nullptr) {
        group = &g;
        break;
      }
    }
    if (group == nullptr) group = &out.emplace_back(ImuGroup{s.sensor_id, s.stamp_ns});
    (accel ? group->accel : group->gyro) = &s;
  }
}

}  // namespace ecompass::transport
