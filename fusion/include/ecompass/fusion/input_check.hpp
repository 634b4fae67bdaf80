// LiveInputCheck: what every live input sample of a component core passes before it reaches an
// algorithm. Any DDS application may write the raw topics when DDS Security is off, so a sample
// may carry anything: NaN, infinity, 1e308, a stamp in 1900 or 2200, a stamp replayed from the
// past or stamped a year ahead. The project's time rules (one per stamp; summarised here):
//   1. a stamp is int64 ns since the Unix epoch, valid 0 .. 4,102,444,800 s (2100-01-01) inclusive;
//   3. per stream (one sensor's samples of one kind) stamps strictly increase;
//   4. live input only: a stamp more than 60 s ahead of the host's wall clock is dropped, so one
//      hostile stamp cannot make rule 3 refuse every later honest sample.
// Values: every component finite and within a plausible bound per stream (a magnetometer reading
// of 1e308 uT is not a field; squaring it overflows the fit). A refused sample is dropped and
// counted by reason; the check never alters a sample.
// Used by the fusion core and the calibrator core (calibration/), which is why it is a library
// of its own (ecompass_input_check) rather than part of either.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace ecompass::fusion {

struct LiveInputCheckParams {
  // Rule 4: a stamp later than the host's wall clock plus this is refused. ns. Default 60 s.
  std::int64_t max_future_ns = 60'000'000'000LL;
};

// Rule 1's range. ns.
inline constexpr std::int64_t kMinStampNs = 0;
inline constexpr std::int64_t kMaxStampNs = 4'102'444'800LL * 1'000'000'000LL;

enum class InputVerdict {
  kAccepted,
  kNonFinite,          // a NaN or infinite component
  kValueOutOfRange,    // a component beyond the stream's bound
  kTimeOutOfRange,     // rule 1
  kTimeNotIncreasing,  // rule 3: equal to or earlier than the stream's previous accepted stamp
  kTimeInFuture,       // rule 4
};
const char* to_string(InputVerdict verdict);  // "non_finite", "value_out_of_range", ...

// Refusals by reason, named as the status counters are.
struct InputRejections {
  std::uint64_t non_finite = 0;
  std::uint64_t value_out_of_range = 0;
  std::uint64_t time_out_of_range = 0;
  std::uint64_t time_not_increasing = 0;
  std::uint64_t time_in_future = 0;
  std::uint64_t total() const {
    return non_finite + value_out_of_range + time_out_of_range + time_not_increasing +
           time_in_future;
  }
  InputRejections& operator+=(const InputRejections& o);
};

class LiveInputCheck {
 public:
  // One stream per entry of `max_abs`: the bound of every component of that stream's values
  // (units of the stream, e.g. uT for a magnetometer).
  LiveInputCheck(const LiveInputCheckParams& params, std::vector<double> max_abs);

  // Checks one sample of `stream` against the rules, `wall_now_ns` being the host's wall clock
  // at arrival. An accepted stamp becomes the stream's newest. `first_of_reason` (optional) is
  // set when this is the first refusal of its reason on this check, so the caller warns once.
  InputVerdict check(std::size_t stream, std::int64_t stamp_ns, const Eigen::Vector3d& value,
                     std::int64_t wall_now_ns, bool* first_of_reason = nullptr);
  // Checks only the stamp (a sample without a vector value).
  InputVerdict check_stamp(std::size_t stream, std::int64_t stamp_ns, std::int64_t wall_now_ns,
                           bool* first_of_reason = nullptr);

  const InputRejections& rejections() const { return rejections_; }
  // Forgets the streams' newest stamps (counters kept), e.g. after a restart of the source.
  void reset_streams();

 private:
  InputVerdict refuse(InputVerdict verdict, bool* first_of_reason);

  LiveInputCheckParams params_;
  std::vector<double> max_abs_;
  std::vector<std::int64_t> newest_;  // per stream; INT64_MIN before the first accepted sample
  InputRejections rejections_;
  unsigned warned_ = 0;  // bit per InputVerdict already reported as first
};

}  // namespace ecompass::fusion
