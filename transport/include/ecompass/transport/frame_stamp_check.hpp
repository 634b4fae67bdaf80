// FrameStampCheck: the project's time rules 1, 3 and 4 (README "Time rules") for CAN frames read
// live from a bus, before they are decoded. A kernel receive stamp comes from the host's realtime
// clock, which can be stepped (NTP, a wrong RTC at boot, an operator), so the stamps of one CAN id
// may stand still, go back or jump years ahead:
//   1. a stamp outside 0 .. 2100-01-01 is dropped (time_out_of_range);
//   3. per stream (CAN id, 11- or 29-bit) stamps strictly increase: a frame whose stamp is equal
//      to or earlier than its stream's last accepted one is dropped (time_not_increasing);
//   4. a stamp more than `max_future_ns` ahead of the host's wall clock at arrival is dropped
//      (time_in_future), so one stamp from a clock jump cannot make rule 3 refuse every later
//      honest frame of its id.
// The caller chooses which frames it checks (the reader: the frames of ids its mapping decodes,
// so a bus of random ids cannot grow the table); `max_streams` bounds memory regardless. A dropped
// frame is counted by reason; the check never alters a frame. Candump logs have rule 3 in the
// CandumpReader and no rule 4 (a recording is not live).
#pragma once

#include <cstddef>
#include <cstdint>
#include <unordered_map>

#include "ecompass/transport/can_frame.hpp"

namespace ecompass::transport {

struct FrameStampCheckParams {
  // Rule 4: a stamp later than the host's wall clock plus this is dropped. ns. Default 60 s.
  std::int64_t max_future_ns = 60'000'000'000LL;
  // Most streams (CAN ids) whose last stamp is kept; a frame of a further id is dropped and
  // counted (streams_refused). Default 1024, far above any module's message count.
  std::size_t max_streams = 1024;
};

enum class StampVerdict {
  kAccepted,
  kOutOfRange,      // rule 1
  kNotIncreasing,   // rule 3
  kInFuture,        // rule 4
  kStreamsRefused,  // a new id beyond max_streams
};
const char* to_string(StampVerdict verdict);  // "accepted", "time_out_of_range", ...

// Drops by reason, named as the reader's status counters are.
struct StampRejections {
  std::uint64_t time_out_of_range = 0;
  std::uint64_t time_not_increasing = 0;
  std::uint64_t time_in_future = 0;
  std::uint64_t streams_refused = 0;
  std::uint64_t total() const {
    return time_out_of_range + time_not_increasing + time_in_future + streams_refused;
  }
};

class FrameStampCheck {
 public:
  explicit FrameStampCheck(const FrameStampCheckParams& params = {});

  // Checks `frame`'s stamp, `wall_now_ns` being the host's wall clock at arrival (ns since the
  // epoch). An accepted stamp becomes its stream's newest. `first_of_reason` (optional) is set
  // when this is the first drop of its reason, so the caller warns once per reason.
  StampVerdict check(const CanFrame& frame, std::int64_t wall_now_ns,
                     bool* first_of_reason = nullptr);

  const StampRejections& rejections() const { return rejections_; }
  std::size_t streams() const { return newest_.size(); }
  // Forgets every stream's newest stamp (counters kept).
  void reset_streams() { newest_.clear(); }

 private:
  StampVerdict refuse(StampVerdict verdict, bool* first_of_reason);

  FrameStampCheckParams params_;
  std::unordered_map<std::uint32_t, std::int64_t> newest_;  // key: id | extended << 31
  StampRejections rejections_;
};

}  // namespace ecompass::transport
