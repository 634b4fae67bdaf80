// A magnetometer's white noise, estimated from its own readings: two readings taken a few
// milliseconds apart differ by noise alone (a hand or a vehicle turns the field by a fraction of
// a microtesla in that time), so the mean absolute difference of such pairs gives the noise's
// standard deviation per axis: for independent N(0, s^2) errors, E|d| = 2 s / sqrt(pi).
//
// Why the calibrator needs it: its buffer thins readings closer than a few percent of the field
// (OnlineCalibrator::Params::min_separation_pct, 2 uT at 50 uT). That suits a 100 Hz module,
// whose noise is about 0.3 uT. White noise grows with the square root of the rate, so a 1 kHz
// module's readings scatter by about 1 uT: at rest every reading then looked new, the buffer
// filled with noise in a fraction of a second and was refitted without end (13 % of a core
// at 1 kHz, tests/bench/bench_pipeline), and the fit of that noise blob was accepted as a
// calibration ("field 12 uT, heading sigma 158 deg"). Readings further apart in time than
// `max_pair_gap_s` are not paired, so a module at 100 Hz or slower gives no estimate and is thinned
// as before.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>

namespace ecompass::calibration {

class ReadingNoise {
 public:
  struct Params {
    // Readings at most this far apart in time form a pair, s. Default 0.005 (rates of 200 Hz
    // and up). The motion between the two adds to the estimate: at 1 kHz and 360 deg/s a 50 uT
    // field turns by 0.3 uT between readings, against about 1 uT of noise; at 200 Hz by 1.6 uT,
    // which only a sustained fast turn shows in the running mean.
    double max_pair_gap_s = 0.005;
    // Pairs needed before an estimate is given, count. Default 100.
    std::size_t min_pairs = 100;
    // Pairs the running mean spans once past min_pairs (exponential weight 1 / this), count.
    // Default 2000 (2 s at 1 kHz): a turn's brief motion barely moves it.
    double averaging_pairs = 2000.0;
  };

  ReadingNoise() = default;
  explicit ReadingNoise(const Params& params) : params_(params) {}

  // Offers the next reading of the stream (stamps increasing; a non-finite one breaks the pair).
  void update(std::int64_t time_ns, const Eigen::Vector3d& mag_uT);
  // Standard deviation of one axis's white noise, uT; NaN until min_pairs pairs were seen.
  double sigma_uT() const;
  std::size_t pairs() const { return pairs_; }
  void reset() { *this = ReadingNoise(params_); }

 private:
  Params params_;
  std::optional<std::int64_t> last_ns_;
  Eigen::Vector3d last_uT_ = Eigen::Vector3d::Zero();
  std::size_t pairs_ = 0;
  double mean_abs_diff_uT_ = 0.0;  // over the axes of the pairs seen
};

}  // namespace ecompass::calibration
