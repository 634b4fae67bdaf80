// FusionCore: everything the live fusion component does for ONE sensor module, without DDS.
// Samples of three inputs (gyroscope, accelerometer, calibrated magnetometer) arrive in any
// interleaving; each passes the LiveInputCheck (finite, plausible, stamp rules), is put back into
// time order by the SampleAligner and fed to the AttitudeEstimator; one heading per time step
// goes to the HeadingSink as soon as every sample of that stamp went into the filter. An input
// silent for stale_after is stale: the newest heading is republished flagged STALE_INPUT, never a
// prediction made up without data. The component (components/fusion/) is wiring: it turns DDS
// samples into push() calls and the sink's estimates into ecompass/heading samples.
//
// Use (one core per sensor_id; not thread-safe: the component serialises calls):
//   FusionCore core(params, sink, notices);
//   core.push({Input::kMag, stamp_ns, field_uT, calibrated}, wall_now_ns);  // per sample
//   core.release();                               // after each batch of samples
//   core.check_stale(now);                        // periodically (e.g. stale_after / 10)
//   core.flush();                                 // at stop
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <string>

#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/input_check.hpp"
#include "ecompass/fusion/sample_aligner.hpp"

namespace ecompass::fusion {

struct FusionCoreParams {
  AttitudeEstimatorParams estimator;
  // An input silent this long (steady clock) stops holding the others back in the time
  // alignment. s. Default 0.5.
  double align_window_s = 0.5;
  // An input silent this long is stale. s. Default 0.5.
  double stale_after_s = 0.5;
  LiveInputCheckParams input;
  // Plausibility bounds of each component of an input, beyond any MEMS sensor's range (the
  // widest gyroscopes reach 70 rad/s, accelerometers +-200 g, magnetometers +-5000 uT).
  double max_abs_rate_radps = 100.0;            // rad/s
  double max_abs_specific_force_mps2 = 2000.0;  // m/s^2
  double max_abs_field_uT = 10000.0;            // uT
};

struct FusionSample {
  Input input = Input::kMag;
  std::int64_t stamp_ns = 0;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();  // rad/s, m/s^2 or uT (calibrated), sensor frame
  bool mag_calibrated = true;  // magnetometer only: false while the calibrator has no calibration
  // The sensor reported saturation (SAMPLE_FLAG_SATURATED): a clipped field or specific force
  // would pull the filter towards a wrong direction, so a magnetometer or accelerometer sample so
  // flagged is counted and not used, like a lost one. A gyroscope sample is used: a clipped rate
  // still turns the right way, where a gap would not turn at all.
  bool saturated = false;
};

struct FusionCounters {
  std::array<std::uint64_t, 3> in{};  // arrived, per Input (gyro, accel, mag)
  std::uint64_t headings_out = 0;
  std::uint64_t late_samples = 0;  // older than what the aligner already released
  std::uint64_t stale_events = 0;
  std::uint64_t filter_resets = 0;  // the filter's state became non-finite and was restarted
  std::uint64_t saturated = 0;      // magnetometer and accelerometer samples not used: saturated
  InputRejections rejected;         // refused by the input check
  FusionCounters& operator+=(const FusionCounters& o);
};

class FusionCore {
 public:
  using Clock = SampleAligner::Clock;
  // A heading to publish: the estimate and its status flags (HEADING_FLAG_*).
  using HeadingSink = std::function<void(const AttitudeEstimate& estimate, std::uint32_t flags)>;
  // Something an operator should read (`warning`: a problem), e.g. "input gyro is stale".
  using NoticeSink = std::function<void(bool warning, const std::string& text)>;

  FusionCore(const FusionCoreParams& params, HeadingSink heading, NoticeSink notice = {});

  // Declination, position, filter details: set up before the first sample.
  AttitudeEstimator& estimator() { return estimator_; }
  // Expected field strength and dip, from the calibration.
  void set_magnetic_reference(double field_uT, double dip_deg);

  // One sample as it arrives (`wall_now_ns`: the host's wall clock, for the future-stamp rule).
  // A refused sample is counted and never reaches the filter.
  InputVerdict push(const FusionSample& sample, std::int64_t wall_now_ns,
                    Clock::time_point now = Clock::now());
  // After a batch of pushes: aligned samples into the filter, completed steps' headings out.
  void release(Clock::time_point now = Clock::now());
  // Periodic: inputs silent for stale_after, or `lost` (the middleware's liveliness), become
  // stale; while one is, the newest heading is republished flagged, at most once per
  // stale_after. No flush of the aligner: a false alarm on a loaded host would release the live
  // inputs ahead of a slower one, whose samples would then be late and dropped.
  void check_stale(Clock::time_point now, const std::array<bool, 3>& lost = {});
  // At stop: everything pending into the filter, the last step's heading out.
  void flush(Clock::time_point now = Clock::now());

  bool any_stale() const;
  std::string stale_inputs() const;  // "gyro,mag"; empty when none
  AttitudeEstimate estimate() const { return estimator_.estimate(); }
  FusionCounters counters() const;

 private:
  struct InputWatch {
    bool seen = false;
    bool stale = false;
    Clock::time_point last{};
  };
  void feed(const AlignedSample& s);
  void write_heading();
  std::uint32_t extra_flags() const;
  void notice(bool warning, const std::string& text) const;

  FusionCoreParams params_;
  HeadingSink heading_;
  NoticeSink notice_;
  AttitudeEstimator estimator_;
  LiveInputCheck check_;
  SampleAligner aligner_;
  std::array<InputWatch, 3> watch_{};
  FusionCounters counters_;
  bool uncalibrated_ = false;
  std::int64_t current_stamp_ = INT64_MIN;
  bool current_written_ = true;
  bool have_last_ = false;
  AttitudeEstimate last_;
  std::uint32_t last_flags_ = 0;
  Clock::time_point last_stale_publish_{};
};

}  // namespace ecompass::fusion
