// The `vehicle` scenario: a road drive built to test heading where vehicles live, repeated until
// the duration is covered (one cycle ~190 s). Per cycle, in order, with 12 s of cruising after
// each manoeuvre:
//   stand with the engine idling (rest: gyro bias), accelerate to 22.5 m/s (0.25 g), cruise
//   past a truck alongside, brake at 0.6 g for 3 s, accelerate to 15 m/s, corner at 0.4 g for
//   10 s (172 deg), pass under a steel bridge, slow to 8 m/s, a roundabout (30 deg right, 300 deg
//   left at 0.4 g, 30 deg right), speed up, then a car park: a ramp up at 8 deg while turning
//   180 deg, two 90 deg turns, a stop, a ramp down, and stand.
// Body attitude follows the vehicle: pitch with the road grade and squat/dive (0.3 deg per
// m/s^2), roll outward with the lateral acceleration (0.5 deg per m/s^2). Vibration: the engine
// (27 Hz, 2nd order of a 4-cylinder at 800 rpm; 0.3 m/s^2 vertical, 0.02 deg: 3.4 deg/s) always,
// the road (11 and 18 Hz, growing with speed) as in `drive`. Field disturbances (added to the Earth
// field with a raised-cosine envelope, recorded in the truth), sizes of iron at 1-3 m from a
// vehicle's compass: the truck alongside (5 s, |dB| 8.6 uT), the bridge overhead (3 s, 13 uT,
// mostly vertical), the car park (45 s of 11 uT with two parked cars passed close, 10 s of 6.6
// and 8.2 uT).
#pragma once

#include <memory>
#include <vector>

#include "ecompass/sim/trajectory.hpp"

namespace ecompass::sim {

// A field disturbance of a scenario: `field_ned_ut` from start_s for duration_s (raised cosine).
struct ScenarioFieldEvent {
  double start_s = 0.0;
  double duration_s = 1.0;
  Eigen::Vector3d field_ned_ut = Eigen::Vector3d::Zero();
};

// The vehicle trajectory for `duration_s` (>= one cycle is not required).
std::unique_ptr<Trajectory> make_vehicle_trajectory(const TrajectoryParams& params,
                                                    double duration_s);
// The iron passed on the drive, in time order, for every cycle starting before duration_s.
std::vector<ScenarioFieldEvent> vehicle_field_events(double duration_s);

}  // namespace ecompass::sim
