// CalibratorCore: everything the live calibrator component does for ONE sensor module, without
// DDS: each magnetometer sample is paired with the accelerometer sample nearest in time (gravity,
// for the dip constraint), offered to the OnlineCalibrator (which refits and accepts), corrected
// with the calibration in force and handed back for publishing; operators' commands (start a
// new calibration, reset, reload the saved state) act on it; the state is saved through a
// CalibratorStore (a file per sensor in the component) when it changes, at most every
// save_period_s and at stop. Every input sample passes fusion::LiveInputCheck first (finite,
// plausible, the project's time rules); refusals are counted, never fitted or corrected.
// A fixed calibration (from a file) disables refits and commands.
//
// Refits and state saves take tens of ms to seconds (a full-buffer fit; an fsync): with an
// Executor (run_background_with) they run elsewhere, a worker thread in the component, so the
// corrected stream never waits for them; their results are applied by the next on_mag() or
// poll(), under the component's serialisation like every other call. Without one they run
// inline, in the call that makes them due (offline use, unit tests).
//
// Use (one core per sensor_id; not thread-safe: the component serialises calls):
//   CalibratorCore core(params, store, on_calibration, on_notice, CalibratorCore::Start::kResume);
//   core.publish_current();                          // the resumed calibration, at once
//   core.on_accel(t_ns, f, wall_now_ns);
//   auto out = core.on_mag(t_ns, raw, wall_now_ns);  // out.accepted: publish out.field_uT
//   core.on_command(CalibratorCommand::kReset);      // the store keeps the previous state aside
//   core.poll(); core.save_if_due(now); ... core.flush();
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <limits>
#include <optional>
#include <string>

#include "ecompass/calibration/online_calibrator.hpp"
#include "ecompass/expected.hpp"
#include "ecompass/fusion/input_check.hpp"

namespace ecompass::calibration {

// The calibration in force, whatever its origin (an online fit or a fixed file), as published.
struct PublishedCalibration {
  std::uint64_t seq = 0;       // 1 for the first accepted calibration, then +1 per acceptance
  std::int64_t stamp_ns = 0;   // when accepted (a fixed file: when loaded), ns since the epoch
  Model model = Model::kAuto;  // kAuto: none
  bool poor = false;           // accepted but poorly determined (see hint)
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  double field_uT = std::numeric_limits<double>::quiet_NaN();
  double dip_deg = std::numeric_limits<double>::quiet_NaN();
  double fit_error_pct = std::numeric_limits<double>::quiet_NaN();
  double coverage_pct = std::numeric_limits<double>::quiet_NaN();
  double heading_uncertainty_deg = std::numeric_limits<double>::quiet_NaN();
  double condition_number = std::numeric_limits<double>::quiet_NaN();
  std::size_t samples = 0;
  std::string hint;
  // m_cal = soft_iron * (m_raw - hard_iron_uT).
  Eigen::Vector3d apply(const Eigen::Vector3d& raw_uT) const {
    return soft_iron * (raw_uT - hard_iron_uT);
  }
};

// Copies the metrics both origins of a calibration name alike (FitMetrics of an online fit, the
// calibration file's fields).
template <typename Metrics>
void copy_metrics(const Metrics& m, PublishedCalibration& c) {
  c.field_uT = m.field_uT;
  c.dip_deg = m.dip_deg;
  c.fit_error_pct = m.fit_error_pct;
  c.coverage_pct = m.coverage_pct;
  c.heading_uncertainty_deg = m.heading_uncertainty_deg;
  c.samples = static_cast<std::size_t>(m.samples);
}

// An online fit as published, with sequence number `seq`.
PublishedCalibration published_from_fit(const OnlineCalibrator::Current& current,
                                        std::uint64_t seq);

// Where a core's state lives.
struct CalibratorStore {
  // The saved state, or why there is none usable (missing, unreadable, corrupt: naming where and
  // what). At start the core then starts clean; a RELOAD command is refused and changes nothing.
  std::function<Expected<OnlineCalibrator>(const OnlineCalibrator::Params&)> load;
  // Saves, or says why it could not.
  std::function<Expected<void>(const OnlineCalibrator&)> save;
  std::string where;  // for messages, e.g. the file's path
  // Before RESET replaces the saved state: keeps a copy of it, to be restored by hand. Returns
  // where (empty: there was nothing saved), or why it could not (the reset is then refused).
  // Unset: no copy is kept.
  std::function<Expected<std::string>()> keep_before_reset;
};

struct CalibratorCoreParams {
  OnlineCalibrator::Params online;
  // A magnetometer sample takes the gravity of the newest accelerometer sample within this. s.
  // Default 0.05 (a 20 Hz accelerometer still pairs).
  double accel_pairing_s = 0.05;
  std::size_t accel_history = 64;  // accelerometer samples kept for pairing
  // The state is saved at least this often while it changes (and on acceptance, commands and
  // stop). s. Default 10.
  double save_period_s = 10.0;
  fusion::LiveInputCheckParams input;
  // Plausibility bounds of each component, beyond any MEMS sensor's range. uT, m/s^2.
  double max_abs_field_uT = 10000.0;
  double max_abs_specific_force_mps2 = 2000.0;
};

enum class CalibratorCommand { kStartNew, kReset, kReload };

struct CalibratorCounters {
  std::uint64_t mag_in = 0, accel_in = 0, calibrated_out = 0;
  std::uint64_t kept = 0, dropped = 0;  // offered to the fit: kept in its buffer / thinned out
  std::uint64_t saturated = 0;          // corrected and passed on, never offered to the fit
  std::uint64_t refits = 0, accepted = 0, rejected = 0;
  std::uint64_t commands = 0, state_saves = 0, state_save_errors = 0;
  // Commands refused: a RELOAD whose saved state is unusable, a RESET whose saved state could
  // not be kept aside first. Nothing changed.
  std::uint64_t command_errors = 0;
  fusion::InputRejections refused;  // by the input check
  CalibratorCounters& operator+=(const CalibratorCounters& o);
};

class CalibratorCore {
 public:
  using Clock = std::chrono::steady_clock;
  using CalibrationSink = std::function<void(const PublishedCalibration&)>;
  enum class Level { kInfo, kWarning, kError };
  using NoticeSink = std::function<void(Level level, const std::string& text)>;
  // Called when the calibration in force is dropped (RESET): the component withdraws the
  // published one, so that late joiners of the durable topic are no longer offered it.
  using WithdrawSink = std::function<void()>;
  // Runs a task on another thread, in submission order (one worker serves many cores).
  using Executor = std::function<void(std::function<void()> task)>;
  enum class Start { kResume, kReset };

  // The calibration is the store's saved one (kResume) or none (kReset).
  CalibratorCore(const CalibratorCoreParams& params, CalibratorStore store, CalibrationSink publish,
                 NoticeSink notice, Start start);
  // A fixed calibration: no refits, no state saved, commands ignored.
  CalibratorCore(const CalibratorCoreParams& params, const PublishedCalibration& fixed,
                 CalibrationSink publish, NoticeSink notice);

  // Publishes the calibration in force, if any (a resumed or fixed one at start).
  void publish_current();

  fusion::InputVerdict on_accel(std::int64_t t_ns, const Eigen::Vector3d& specific_force_mps2,
                                std::int64_t wall_now_ns);
  struct MagOutput {
    fusion::InputVerdict verdict = fusion::InputVerdict::kAccepted;  // refused: nothing to publish
    Eigen::Vector3d field_uT = Eigen::Vector3d::Zero();  // corrected (raw while uncalibrated)
    std::uint64_t calibration_seq = 0;                   // 0: uncalibrated
  };
  // `saturated`: the sensor reported saturation (SAMPLE_FLAG_SATURATED). Its clipped field lies
  // inside the true ellipsoid and would pull the fit, so it is corrected and passed on, never
  // fitted.
  MagOutput on_mag(std::int64_t t_ns, const Eigen::Vector3d& raw_uT, std::int64_t wall_now_ns,
                   bool saturated = false);
  void on_command(CalibratorCommand command);

  // Refits and saves run on `executor` from now on (unset: inline). The executor must run every
  // task it is given; the tasks hold copies, never the core.
  void run_background_with(Executor executor) { executor_ = std::move(executor); }
  // What RESET calls after dropping the calibration (unset: nothing).
  void withdraw_with(WithdrawSink withdraw) { withdraw_ = std::move(withdraw); }
  // Applies finished background work: an accepted refit is published and saved.
  void poll();
  // Saves the state if it changed and save_period_s passed since the last save.
  void save_if_due(Clock::time_point now = Clock::now());
  // At stop: waits up to `wait` for background work, applies it, and saves a changed state
  // here and now. False when the state is not on disk (its last save failed or did not finish):
  // what was learned since the last good save is lost, and the caller must say so.
  bool flush(std::chrono::milliseconds wait = std::chrono::milliseconds(3000));
  // The newest state save failed (and none succeeded since); its error.
  const std::string& save_error() const { return save_error_; }

  bool fixed() const { return fixed_; }
  const std::optional<PublishedCalibration>& active() const { return active_; }
  CalibratorCounters counters() const;
  // Fit progress; bins the whole buffer: call when reporting, not per sample.
  OnlineCalibrator::Progress progress() const { return calibrator_.progress(); }
  const OnlineCalibrator& calibrator() const { return calibrator_; }
  // "calibrated, coverage 80%, 300 samples, heading sigma 0.40 deg" (as the status detail).
  std::string detail() const;

 private:
  const Eigen::Vector3d* paired_accel(std::int64_t t_ns) const;
  void start_refit();
  void finish_refit();
  void accept_current();
  void save();
  void finish_save();
  void notice(bool warning, const std::string& text) const;
  void error(const std::string& text) const;
  void reset_command();
  void reload_command();
  std::string save_error_;
  template <typename R>
  std::future<R> run(std::function<R()> task);

  CalibratorCoreParams params_;
  CalibratorStore store_;
  CalibrationSink publish_;
  NoticeSink notice_;
  WithdrawSink withdraw_;
  bool fixed_ = false;
  OnlineCalibrator calibrator_;
  std::optional<PublishedCalibration> active_;
  std::uint64_t seq_ = 0;
  fusion::LiveInputCheck check_;
  std::deque<std::pair<std::int64_t, Eigen::Vector3d>> accels_;
  CalibratorCounters counters_;
  bool dirty_ = false;
  Clock::time_point last_save_ = Clock::now();
  Executor executor_;
  std::int64_t last_mag_ns_ = 0;  // the newest accepted sample's time: "now" for aged scores
  // A refit in flight and the calibrator generation it was taken from (a command that replaces
  // the calibrator makes its result stale).
  std::future<FitResult> refit_;
  std::uint64_t generation_ = 0, refit_generation_ = 0;
  std::future<Expected<void>> save_;  // a save in flight
  bool save_again_ = false;           // a save was asked for while one was in flight
};

}  // namespace ecompass::calibration
