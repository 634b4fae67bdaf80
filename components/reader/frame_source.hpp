// Where the reader's CAN frames come from: a live SocketCAN interface, a candump log (as fast as
// possible or paced), or the simulator in-process. One interface so the reader's publishing path
// is the same for all three.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ecompass/component/status_reporter.hpp"
#include "ecompass/expected.hpp"
#include "ecompass/sim/sample_generator.hpp"
#include "ecompass/transport/bus_state.hpp"
#include "ecompass/transport/can_frame.hpp"
#include "ecompass/transport/candump.hpp"

namespace ecompass::reader {

enum class SourceStatus { kFrames, kIdle, kInterfaceDown, kEnd, kError };

// What one next() call gave: a status, distinct for an idle bus (timeout), and the error's
// message with kError (the source stays usable).
struct SourceResult {
  SourceStatus status = SourceStatus::kIdle;
  std::string error;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Appends frames and bus events; waits up to `timeout` when nothing is ready.
  virtual SourceResult next(std::vector<transport::CanFrame>& frames,
                            std::vector<transport::BusEvent>& events,
                            std::chrono::nanoseconds timeout) = 0;
  // Frame `index` of those the last next() appended was refused by the decoder (CRC, counter,
  // length): a source whose time rule it entered takes it back (a log's per-stream clock).
  virtual void refused(std::size_t /*index*/) {}
  virtual std::string describe() const = 0;
  virtual void add_counters(component::Counters& counters) const = 0;
  virtual bool simulated() const { return false; }
  // Records the source itself dropped as not in time order (a log's per-stream clock); they
  // never reach the decoder's frame count.
  virtual std::uint64_t records_out_of_order() const { return 0; }
};

struct CanSourceOptions {
  std::string interface;
  std::string filters;  // candump filter syntax, empty: all frames
  bool fd = true;
};
// A source, or the message saying why it cannot be opened.
using OpenedSource = Expected<std::unique_ptr<FrameSource>>;

OpenedSource open_can_source(const CanSourceOptions& options);

struct CandumpSourceOptions {
  std::string path;
  bool paced = false;
  double speed = 1.0;
  // The streams whose broken time fails the replay at its end (CandumpReader::time_order_error):
  // the mapped ones. Empty: every stream.
  transport::CandumpReader::StreamFilter counts;
};
OpenedSource open_candump_source(const CandumpSourceOptions& options);

struct SimSourceOptions {
  sim::SimParams params;
  bool fd = false;
  double speed = 1.0;  // pacing relative to real time; 0: as fast as possible
  // The module's description the frames are encoded with (the reader decodes by the same);
  // empty: the reference module's, classic or `fd`.
  std::string dbc, mapping;
};
OpenedSource open_sim_source(const SimSourceOptions& options);

}  // namespace ecompass::reader
