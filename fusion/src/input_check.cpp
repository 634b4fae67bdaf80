#include "ecompass/fusion/input_check.hpp"

#include <cmath>
#include <limits>
#include <utility>

namespace ecompass::fusion {

const char* to_string(InputVerdict verdict) {
  switch (verdict) {
    case InputVerdict::kAccepted:
      return "accepted";
    case InputVerdict::kNonFinite:
      return "non_finite";
    case InputVerdict::kValueOutOfRange:
      return "value_out_of_range";
    case InputVerdict::kTimeOutOfRange:
      return "time_out_of_range";
    case InputVerdict::kTimeNotIncreasing:
      return "time_not_increasing";
    case InputVerdict::kTimeInFuture:
      return "time_in_future";
  }
  return "unknown";
}

InputRejections& InputRejections::operator+=(const InputRejections& o) {
  non_finite += o.non_finite;
  value_out_of_range += o.value_out_of_range;
  time_out_of_range += o.time_out_of_range;
  time_not_increasing += o.time_not_increasing;
  time_in_future += o.time_in_future;
  return *this;
}

LiveInputCheck::LiveInputCheck(const LiveInputCheckParams& params, std::vector<double> max_abs)
    : params_(params),
      max_abs_(std::move(max_abs)),
      newest_(max_abs_.size(), std::numeric_limits<std::int64_t>::min()) {}

InputVerdict LiveInputCheck::refuse(InputVerdict verdict, bool* first_of_reason) {
  switch (verdict) {
    case InputVerdict::kNonFinite:
      ++rejections_.non_finite;
      break;
    case InputVerdict::kValueOutOfRange:
      ++rejections_.value_out_of_range;
      break;
    case InputVerdict::kTimeOutOfRange:
      ++rejections_.time_out_of_range;
      break;
    case InputVerdict::kTimeNotIncreasing:
      ++rejections_.time_not_increasing;
      break;
    case InputVerdict::kTimeInFuture:
      ++rejections_.time_in_future;
      break;
    case InputVerdict::kAccepted:
      return verdict;
  }
  const unsigned bit = 1u << static_cast<unsigned>(verdict);
  if (first_of_reason) *first_of_reason = (warned_ & bit) == 0;
  warned_ |= bit;
  return verdict;
}

InputVerdict LiveInputCheck::check(std::size_t stream, std::int64_t stamp_ns,
                                   const Eigen::Vector3d& value, std::int64_t wall_now_ns,
                                   bool* first_of_reason) {
  if (first_of_reason) *first_of_reason = false;
  if (!value.allFinite()) return refuse(InputVerdict::kNonFinite, first_of_reason);
  if (value.cwiseAbs().maxCoeff() > max_abs_.at(stream)) {
    return refuse(InputVerdict::kValueOutOfRange, first_of_reason);
  }
  return check_stamp(stream, stamp_ns, wall_now_ns, first_of_reason);
}

InputVerdict LiveInputCheck::check_stamp(std::size_t stream, std::int64_t stamp_ns,
                                         std::int64_t wall_now_ns, bool* first_of_reason) {
  if (first_of_reason) *first_of_reason = false;
  if (stamp_ns < kMinStampNs || stamp_ns > kMaxStampNs) {
    return refuse(InputVerdict::kTimeOutOfRange, first_of_reason);
  }
  // Both operands are within [0, 2100]: the difference cannot overflow.
  if (wall_now_ns >= kMinStampNs && wall_now_ns <= kMaxStampNs &&
      stamp_ns - wall_now_ns > params_.max_future_ns) {
    return refuse(InputVerdict::kTimeInFuture, first_of_reason);
  }
  auto& newest = newest_.at(stream);
  if (stamp_ns <= newest) return refuse(InputVerdict::kTimeNotIncreasing, first_of_reason);
  newest = stamp_ns;
  return InputVerdict::kAccepted;
}

void LiveInputCheck::reset_streams() {
  for (auto& n : newest_) n = std::numeric_limits<std::int64_t>::min();
}

}  // namespace ecompass::fusion
