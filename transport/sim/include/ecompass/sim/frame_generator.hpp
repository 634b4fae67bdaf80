// The simulated sensor module on the bus: the samples of SampleGenerator encoded into the CAN
// frames of a DBC + mapping (the reference module's in deploy/can/ by default), with the alive
// counter and CRC the mapping defines, one frame at a time in time order.
//
//   auto created = FrameGenerator::create_reference(params, /*fd=*/false);
//   if (!created) fail(created.error());
//   while (auto f = created->next_frame()) send(f->frame);   // f->samples: what it holds
//
// For the CAN FD variant (one frame carries mag, accel and gyro sampled together) every sensor
// of a message must have the same rate; create() says so otherwise. Frames of one instant share
// its stamp (start_ns + t); a live sender paces them with Pacer (pacer.hpp).
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "ecompass/sim/sample_generator.hpp"
#include "ecompass/transport/can_frame.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"

namespace ecompass::sim {

// Paths of the reference module's DBC and mapping (deploy/can/ of this source tree), classic or
// FD variant.
std::string reference_dbc_path(bool fd);
std::string reference_mapping_path(bool fd);

struct SimFrame {
  transport::CanFrame frame;          // stamp_ns = the samples' time
  std::string message;                // DBC message name
  std::vector<SensorSample> samples;  // the samples encoded in it (body frame, before quantisation)
};

class FrameGenerator;
// The generator, or the error naming the file, message or parameter at fault.
using FrameGeneratorCreateResult = Expected<FrameGenerator>;

class FrameGenerator {
 public:
  using CreateResult = FrameGeneratorCreateResult;
  // Encodes with `dbc` + `mapping`. Sensors the mapping does not carry are simulated but not sent.
  static CreateResult create(const SimParams& params, const transport::DbcDatabase& dbc,
                             const transport::Mapping& mapping);
  // Loads a DBC and a mapping file, then create().
  static CreateResult create_from_files(const SimParams& params, const std::string& dbc_path,
                                        const std::string& mapping_path);
  // The reference module (deploy/can/), classic or FD variant.
  static CreateResult create_reference(const SimParams& params, bool fd);

  // The next frame in time order, or nullopt when the scenario is over.
  std::optional<SimFrame> next_frame();

  // Ground truth at t, s since the start (see SampleGenerator::truth).
  TruthSample truth(double t_s) const { return samples_.truth(t_s); }
  const SampleGenerator& sample_generator() const { return samples_; }
  const SimParams& params() const { return samples_.params(); }
  // Messages sent, in mapping order.
  const std::vector<std::string>& messages() const { return message_names_; }
  std::uint64_t frames_generated() const { return frames_generated_; }
  // Sensor values beyond the DBC's signal ranges, sent saturated (SampleEncoder).
  std::uint64_t values_out_of_range() const { return encoder_.values_out_of_range(); }

 private:
  struct Route {
    std::string message;
    std::vector<SensorKind> sensors;  // sensors of the message (simulator kinds)
  };
  FrameGenerator(const SimParams& params, transport::SampleEncoder encoder,
                 std::vector<Route> routes);
  void fill();  // encodes the frames of the next sample instant into pending_

  SampleGenerator samples_;
  transport::SampleEncoder encoder_;
  std::vector<Route> routes_;
  std::vector<std::string> message_names_;
  std::deque<SimFrame> pending_;
  std::uint64_t frames_generated_ = 0;
};

}  // namespace ecompass::sim
