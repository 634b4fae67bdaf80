// Online magnetometer calibration: fed one sample at a time, keeps a bounded, spatially thinned
// buffer, refits periodically and accepts a new calibration only when it is better than the
// current one, whose score ages (after NXP's eCompass solver, which lets the fit error of the
// stored calibration grow with time so that a newer fit eventually replaces it).
//
// Acceptance rule: a refit that is not rejected replaces the current calibration when its
// predicted heading uncertainty is lower than the current one's aged uncertainty,
//   sigma_new < sigma_current * exp(age / aging_time_s),
// or when there is no current calibration.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "ecompass/calibration/ellipsoid_fit.hpp"
#include "ecompass/calibration/reading_noise.hpp"

namespace ecompass::calibration {

class OnlineCalibrator {
 public:
  struct Params {
    EllipsoidFit::Params fit;    // the batch fit run on the buffer
    std::size_t capacity = 600;  // samples kept at most; when full the oldest is replaced
    // A new reading closer than this (percent of the field strength, or of the buffer's radius
    // before the first calibration) to a kept one is a near-duplicate and is dropped.
    double min_separation_pct = 4.0;
    // A new reading closer than this many standard deviations of the sensor's own noise (per
    // axis, ReadingNoise: estimated from readings taken at 200 Hz or faster) to a kept one is a
    // near-duplicate too, whatever min_separation_pct says. Default 3: two readings of one
    // field direction differ by sqrt(6) s in RMS.
    double noise_separation = 3.0;
    ReadingNoise::Params noise;       // how that noise is estimated
    std::size_t min_samples = 60;     // first refit once this many samples are kept
    std::size_t refit_interval = 50;  // then refit after every this many newly kept samples
    double aging_time_s = 7200.0;     // the current calibration's score grows by e in this time
  };

  struct Sample {
    std::int64_t time_ns = 0;
    Eigen::Vector3d mag_uT = Eigen::Vector3d::Zero();
    Eigen::Vector3d accel_mps2 =
        Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  };

  // What one update() did.
  enum class Event {
    kDropped,    // near-duplicate (or non-finite) reading, not kept
    kKept,       // kept in the buffer, no refit yet
    kRefitKept,  // refitted; the current calibration stays (refit rejected or not better)
    kAccepted,   // refitted and the new calibration was accepted
    kRefitDue,   // add() only: kept, and a refit is due (take_refit_job)
  };

  struct Progress {
    std::size_t fed = 0;        // readings offered
    std::size_t samples = 0;    // readings in the buffer
    double coverage_pct = 0.0;  // of the buffer, in the current calibration's frame
    bool calibrated = false;
    double fit_error_pct = std::numeric_limits<double>::quiet_NaN();  // current calibration
    double heading_uncertainty_deg =
        std::numeric_limits<double>::quiet_NaN();  // current calibration
    std::size_t refits = 0, accepted = 0, rejected = 0;
    std::string last_reason;  // of the last refit (why chosen / why rejected)
    // The magnetometer's noise per axis (ReadingNoise), uT; NaN until estimated (never for a
    // module slower than 200 Hz). Not saved: learnt again within a second after a restart.
    double noise_uT = std::numeric_limits<double>::quiet_NaN();
  };

  // The accepted calibration and when it was accepted.
  struct Current {
    FitResult fit;
    std::int64_t accepted_ns = 0;
  };

  // A fit whose predicted heading uncertainty is not within 0 to this (deg; infinite or NaN
  // when the prediction is degenerate) is counted rejected, never made current: such a heading
  // means nothing. A saved state holding one is refused.
  static constexpr double kMaxHeadingUncertaintyDeg = 180.0;

  OnlineCalibrator() = default;
  explicit OnlineCalibrator(const Params& params) : params_(params) {}
  const Params& params() const { return params_; }

  // Offers one reading (accelerometer optional: null or NaN for none) and refits when due:
  // add(), then take_refit_job(), RefitJob::run() and finish_refit() at once.
  Event update(std::int64_t time_ns, const Eigen::Vector3d& mag_uT,
               const Eigen::Vector3d* accel_mps2 = nullptr);
  // Refits the buffer now (as update() does periodically).
  Event refit(std::int64_t now_ns);

  // The same in steps, so that the fit (tens of ms to seconds for a full buffer) can run on
  // another thread while readings keep coming: add() keeps or drops a reading and says when a
  // refit is due (kRefitDue, again with every kept reading until a job is taken);
  // take_refit_job() copies the buffer out and counts the refit; the job's run() is pure;
  // finish_refit() judges its result against the current calibration (aged to `now_ns`).
  // Readings added meanwhile count towards the next refit.
  struct RefitJob {
    EllipsoidFit::Params fit;
    std::vector<Eigen::Vector3d> mag_uT;
    std::vector<Eigen::Vector3d> accel_mps2;  // empty: no reading in the buffer had gravity
    FitResult run() const;
  };
  Event add(std::int64_t time_ns, const Eigen::Vector3d& mag_uT,
            const Eigen::Vector3d* accel_mps2 = nullptr);
  RefitJob take_refit_job();
  Event finish_refit(FitResult result, std::int64_t now_ns);

  bool has_calibration() const { return current_.has_value(); }
  const std::optional<Current>& current() const { return current_; }
  // The current calibration's score (heading uncertainty, deg) aged to `now_ns`.
  double aged_score(std::int64_t now_ns) const;
  Progress progress() const;
  const std::vector<Sample>& buffer() const { return buffer_; }
  void reset();

  // Everything the calibrator learnt: enough to resume after a restart (the state file,
  // calibration_state_file.hpp in ecompass_calibration_io, stores it as JSON).
  struct State {
    std::vector<Sample> buffer;   // kept readings, at most Params::capacity
    std::size_t next_slot = 0;    // ring position overwritten next once the buffer is full
    std::size_t since_refit = 0;  // kept readings since the last refit
    std::size_t fed = 0, refits = 0, accepted = 0, rejected = 0;  // counters, as in Progress
    std::string last_reason;
    std::optional<Current> current;  // the accepted calibration
  };
  State getState() const;
  // Restores `state` (a smaller capacity keeps the newest readings). An inconsistent state
  // (counters that contradict each other, a next_slot beyond the buffer, non-finite readings,
  // an implausible calibration (calibration_check.hpp), a heading uncertainty not within
  // 0-kMaxHeadingUncertaintyDeg, a sphere whose soft iron is not the identity) is refused:
  // returns why and leaves the calibrator as it was. Stamps are the loader's to check (it knows
  // the clock: calibration_state_file.hpp).
  std::string setState(const State& state);

 private:
  double separation_scale() const;
  bool near_duplicate(const Eigen::Vector3d& mag) const;

  Params params_;
  ReadingNoise noise_{params_.noise};
  std::vector<Sample> buffer_;
  std::size_t next_slot_ = 0;    // ring position to overwrite when full
  std::size_t since_refit_ = 0;  // kept samples since the last refit
  std::size_t fed_ = 0, refits_ = 0, accepted_ = 0, rejected_ = 0;
  std::string last_reason_;
  std::optional<Current> current_;
};

}  // namespace ecompass::calibration
