#include "ecompass/transport/frame_stamp_check.hpp"

#include <algorithm>

namespace ecompass::transport {

const char* to_string(StampVerdict verdict) {
  switch (verdict) {
    case StampVerdict::kAccepted:
      return "accepted";
    case StampVerdict::kOutOfRange:
      return "time_out_of_range";
    case StampVerdict::kNotIncreasing:
      return "time_not_increasing";
    case StampVerdict::kInFuture:
      return "time_in_future";
    case StampVerdict::kStreamsRefused:
      return "streams_refused";
  }
  return "unknown";
}

FrameStampCheck::FrameStampCheck(const FrameStampCheckParams& params) : params_(params) {}

StampVerdict FrameStampCheck::check(const CanFrame& frame, std::int64_t wall_now_ns,
                                    bool* first_of_reason) {
  if (first_of_reason) *first_of_reason = false;
  if (!is_valid_stamp(frame.stamp_ns)) return refuse(StampVerdict::kOutOfRange, first_of_reason);
  // The stamp is within 0 .. 2100 and the clock taken as at least 0, so the difference cannot
  // overflow (a host clock before 1970 judges every valid stamp by the epoch).
  const std::int64_t now = std::max<std::int64_t>(wall_now_ns, 0);
  if (frame.stamp_ns - now > params_.max_future_ns)
    return refuse(StampVerdict::kInFuture, first_of_reason);
  const std::uint32_t key = frame.id | (frame.extended ? 0x80000000u : 0u);
  auto it = newest_.find(key);
  if (it == newest_.end()) {
    if (newest_.size() >= params_.max_streams)
      return refuse(StampVerdict::kStreamsRefused, first_of_reason);
    newest_.emplace(key, frame.stamp_ns);
    return StampVerdict::kAccepted;
  }
  if (frame.stamp_ns <= it->second) return refuse(StampVerdict::kNotIncreasing, first_of_reason);
  it->second = frame.stamp_ns;
  return StampVerdict::kAccepted;
}

StampVerdict FrameStampCheck::refuse(StampVerdict verdict, bool* first_of_reason) {
  std::uint64_t* counter = nullptr;
  switch (verdict) {
    case StampVerdict::kOutOfRange:
      counter = &rejections_.time_out_of_range;
      break;
    case StampVerdict::kNotIncreasing:
      counter = &rejections_.time_not_increasing;
      break;
    case StampVerdict::kInFuture:
      counter = &rejections_.time_in_future;
      break;
    case StampVerdict::kStreamsRefused:
      counter = &rejections_.streams_refused;
      break;
    case StampVerdict::kAccepted:
      return verdict;
  }
  if (first_of_reason) *first_of_reason = (*counter == 0);
  ++*counter;
  return verdict;
}

}  // namespace ecompass::transport
