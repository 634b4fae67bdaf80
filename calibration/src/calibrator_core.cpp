#include "ecompass/calibration/calibrator_core.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ecompass::calibration {

namespace {
enum Stream : std::size_t { kMagStream = 0, kAccelStream = 1 };
}  // namespace

PublishedCalibration published_from_fit(const OnlineCalibrator::Current& current,
                                        std::uint64_t seq) {
  const auto& fit = current.fit;
  const auto& m = fit.metrics;
  PublishedCalibration c;
  c.seq = seq;
  c.stamp_ns = current.accepted_ns;
  c.model = fit.model;
  c.poor = fit.quality != Quality::kGood;
  c.hard_iron_uT = fit.calibration.hard_iron_uT;
  c.soft_iron = fit.calibration.soft_iron;
  copy_metrics(m, c);
  c.condition_number = m.condition_number;
  c.hint = fit.hint;
  return c;
}

CalibratorCounters& CalibratorCounters::operator+=(const CalibratorCounters& o) {
  mag_in += o.mag_in, accel_in += o.accel_in, calibrated_out += o.calibrated_out;
  kept += o.kept, dropped += o.dropped, saturated += o.saturated;
  refits += o.refits, accepted += o.accepted, rejected += o.rejected;
  commands += o.commands, state_saves += o.state_saves, state_save_errors += o.state_save_errors;
  command_errors += o.command_errors;
  refused += o.refused;
  return *this;
}

CalibratorCore::CalibratorCore(const CalibratorCoreParams& params, CalibratorStore store,
                               CalibrationSink publish, NoticeSink notice, Start start)
    : params_(params),
      store_(std::move(store)),
      publish_(std::move(publish)),
      notice_(std::move(notice)),
      calibrator_(params.online),
      check_(params.input, {params.max_abs_field_uT, params.max_abs_specific_force_mps2}) {
  if (start == Start::kReset) {
    this->notice(false,
                 "--reset: starting with no calibration; " + store_.where + " will be replaced");
    return;
  }
  // At start an unusable state is no reason not to run: a clean start, said (a corrupt file was
  // kept aside by the store).
  if (auto loaded = store_.load(params_.online)) {
    calibrator_ = *std::move(loaded);
  } else {
    this->notice(true, loaded.error() + "; starting clean");
  }
  if (!calibrator_.current()) return;
  // The accepted count in the saved state is the calibration's sequence: it continues.
  seq_ = std::max<std::uint64_t>(1, calibrator_.progress().accepted);
  active_ = published_from_fit(*calibrator_.current(), seq_);
  this->notice(false, fmt::format("resumed calibration #{} from {}", seq_, store_.where));
}

CalibratorCore::CalibratorCore(const CalibratorCoreParams& params,
                               const PublishedCalibration& fixed, CalibrationSink publish,
                               NoticeSink notice)
    : params_(params),
      publish_(std::move(publish)),
      notice_(std::move(notice)),
      fixed_(true),
      calibrator_(params.online),
      active_(fixed),
      seq_(fixed.seq),
      check_(params.input, {params.max_abs_field_uT, params.max_abs_specific_force_mps2}) {}

void CalibratorCore::notice(bool warning, const std::string& text) const {
  if (notice_) notice_(warning ? Level::kWarning : Level::kInfo, text);
}

void CalibratorCore::error(const std::string& text) const {
  if (notice_) notice_(Level::kError, text);
}

void CalibratorCore::publish_current() {
  if (active_ && publish_) publish_(*active_);
}

fusion::InputVerdict CalibratorCore::on_accel(std::int64_t t_ns, const Eigen::Vector3d& f,
                                              std::int64_t wall_now_ns) {
  ++counters_.accel_in;
  bool first = false;
  const auto v = check_.check(kAccelStream, t_ns, f, wall_now_ns, &first);
  if (first)
    notice(true,
           fmt::format("accel sample stamped {} ns refused ({}); further refusals are only counted",
                       t_ns, fusion::to_string(v)));
  if (v != fusion::InputVerdict::kAccepted) return v;
  accels_.emplace_back(t_ns, f);
  if (accels_.size() > params_.accel_history) accels_.pop_front();
  return v;
}

const Eigen::Vector3d* CalibratorCore::paired_accel(std::int64_t t_ns) const {
  const auto window = static_cast<std::int64_t>(params_.accel_pairing_s * 1e9);
  for (auto it = accels_.rbegin(); it != accels_.rend(); ++it) {
    // Both stamps passed the range check: the difference cannot overflow.
    if (std::abs(it->first - t_ns) <= window) return &it->second;
  }
  return nullptr;
}

CalibratorCore::MagOutput CalibratorCore::on_mag(std::int64_t t_ns, const Eigen::Vector3d& raw,
                                                 std::int64_t wall_now_ns, bool saturated) {
  ++counters_.mag_in;
  MagOutput out;
  bool first = false;
  out.verdict = check_.check(kMagStream, t_ns, raw, wall_now_ns, &first);
  if (first)
    notice(true,
           fmt::format("mag sample stamped {} ns refused ({}); further refusals are only counted",
                       t_ns, fusion::to_string(out.verdict)));
  if (out.verdict != fusion::InputVerdict::kAccepted) return out;
  if (saturated) ++counters_.saturated;
  if (!fixed_) {
    last_mag_ns_ = t_ns;
    poll();
  }
  if (!fixed_ && !saturated) {
    const auto ev = calibrator_.add(t_ns, raw, paired_accel(t_ns));
    if (ev == OnlineCalibrator::Event::kDropped) {
      ++counters_.dropped;
    } else {
      ++counters_.kept;
      dirty_ = true;
    }
    if (ev == OnlineCalibrator::Event::kRefitDue) start_refit();
  }
  out.field_uT = active_ ? active_->apply(raw) : raw;
  out.calibration_seq = active_ ? active_->seq : 0;
  ++counters_.calibrated_out;
  return out;
}

template <typename R>
std::future<R> CalibratorCore::run(std::function<R()> task) {
  auto packaged = std::make_shared<std::packaged_task<R()>>(std::move(task));
  std::future<R> result = packaged->get_future();
  if (executor_)
    executor_([packaged] { (*packaged)(); });
  else
    (*packaged)();
  return result;
}

namespace {
template <typename R>
bool ready(const std::future<R>& f) {
  return f.valid() && f.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
}
}  // namespace

void CalibratorCore::start_refit() {
  if (refit_.valid()) return;  // one at a time: due again with the next kept sample
  refit_generation_ = generation_;
  refit_ = run<FitResult>([job = calibrator_.take_refit_job()] { return job.run(); });
  if (ready(refit_)) finish_refit();
}

void CalibratorCore::finish_refit() {
  FitResult result;
  try {
    result = refit_.get();
  } catch (const std::exception& e) {
    notice(true, std::string("refit failed: ") + e.what());
    return;
  }
  if (refit_generation_ != generation_) return;  // the calibrator was replaced meanwhile
  dirty_ = true;
  if (calibrator_.finish_refit(std::move(result), last_mag_ns_) ==
      OnlineCalibrator::Event::kAccepted)
    accept_current();
}

void CalibratorCore::poll() {
  if (ready(refit_)) finish_refit();
  if (ready(save_)) finish_save();
}

void CalibratorCore::accept_current() {
  active_ = published_from_fit(*calibrator_.current(), ++seq_);
  publish_current();
  save();
}

void CalibratorCore::on_command(CalibratorCommand command) {
  ++counters_.commands;
  if (fixed_) {
    notice(true, "command ignored: running with a fixed calibration");
    return;
  }
  switch (command) {
    case CalibratorCommand::kReset:
      return reset_command();
    case CalibratorCommand::kStartNew:
      // The current calibration stays in force until a new one is accepted.
      calibrator_ = OnlineCalibrator(params_.online);
      notice(false, std::string("command: start a new calibration") +
                        (active_ ? " (current one stays until replaced)" : ""));
      break;
    case CalibratorCommand::kReload:
      return reload_command();
  }
  ++generation_;  // every command replaced the calibrator: a refit in flight is of the old one
  dirty_ = true;
  save();
}

void CalibratorCore::reset_command() {
  std::string kept;
  if (store_.keep_before_reset) {
    // The copy must hold what is on disk now: a save in flight lands first.
    if (save_.valid()) {
      save_.wait();
      finish_save();
    }
    auto copy = store_.keep_before_reset();
    if (!copy) {
      ++counters_.command_errors;
      error("command: reset refused: " + copy.error() +
            "; the calibration in force, the buffer and " + store_.where + " are kept");
      return;
    }
    kept = *copy;
  }
  calibrator_.reset();
  const bool published = active_.has_value();
  active_.reset();
  // Late joiners are no longer offered the dropped calibration.
  if (published && withdraw_) withdraw_();
  notice(false, "command: reset (no calibration)" +
                    (kept.empty() ? std::string()
                                  : "; the previous state is kept as " + kept +
                                        " (to restore it: stop the calibrator, rename it to " +
                                        store_.where + ")"));
  ++generation_;
  dirty_ = true;
  save();
}

void CalibratorCore::reload_command() {
  // A RELOAD replaces what runs with what is saved only when the saved state is usable; else
  // the calibration in force stays (an unusable file at start is a clean start: not here).
  auto loaded = store_.load(params_.online);
  if (!loaded) {
    ++counters_.command_errors;
    error("command: reload refused: " + loaded.error() + "; the calibration in force" +
          (active_ ? fmt::format(" (#{})", active_->seq) : std::string(" (none)")) +
          " and the buffer are kept, and saved to " + store_.where + " again");
    dirty_ = true;  // the file (kept aside if corrupt) holds the state in force again
    save();
    return;
  }
  calibrator_ = *std::move(loaded);
  if (calibrator_.current()) {
    active_ = published_from_fit(*calibrator_.current(), ++seq_);
    publish_current();
  }
  notice(false, "command: reloaded " + store_.where);
  ++generation_;
  dirty_ = true;
  save();
}

void CalibratorCore::save() {
  if (fixed_) return;
  if (save_.valid()) {  // in order: the next save starts when this one has finished
    save_again_ = true;
    return;
  }
  save_again_ = false;
  dirty_ = false;
  save_ =
      run<Expected<void>>([save = store_.save, snapshot = calibrator_] { return save(snapshot); });
  if (ready(save_)) finish_save();
}

void CalibratorCore::finish_save() {
  std::string err;
  try {
    err = save_.get().error();
  } catch (const std::exception& e) {
    err = std::string("state save failed: ") + e.what();
  }
  if (!err.empty()) {
    // Said once, then every tenth time: a state path that cannot be written fails at every
    // save period, and the health (state_save_errors, save_error()) keeps saying it meanwhile.
    const std::uint64_t n = ++counters_.state_save_errors;
    dirty_ = true;  // kept for the next save
    if (n == 1 || err != save_error_)
      notice(true, err);
    else if (n % 10 == 0)
      notice(true, err + " (" + std::to_string(n) + " failed saves)");
    save_error_ = err;
  } else {
    ++counters_.state_saves;
    if (!save_error_.empty()) notice(false, "state saved again after a failed save");
    save_error_.clear();
  }
  if (save_again_) save();
}

void CalibratorCore::save_if_due(Clock::time_point now) {
  if (!dirty_ || now - last_save_ <= std::chrono::duration<double>(params_.save_period_s)) return;
  save();
  last_save_ = now;
}

bool CalibratorCore::flush(std::chrono::milliseconds wait) {
  const auto until = Clock::now() + wait;
  if (refit_.valid() && refit_.wait_until(until) == std::future_status::ready) finish_refit();
  // finish_save() starts the save asked for meanwhile, if any: wait for that one too.
  while (save_.valid() && save_.wait_until(until) == std::future_status::ready) finish_save();
  if (save_.valid()) {
    // Saving here as well could land before the late one and be replaced by the older state.
    notice(true, "a background state save did not finish at stop; later changes are not saved");
    return false;
  }
  if (fixed_) return true;
  if (dirty_) {
    Executor background = std::move(executor_);
    executor_ = nullptr;  // the last save runs here: on disk before the process ends
    save();
    executor_ = std::move(background);
  }
  return save_error_.empty();
}

CalibratorCounters CalibratorCore::counters() const {
  CalibratorCounters c = counters_;
  // The fit's own counts; they continue from a resumed state.
  const auto p = calibrator_.progress();
  c.refits = p.refits, c.accepted = p.accepted, c.rejected = p.rejected;
  c.refused = check_.rejections();
  return c;
}

std::string CalibratorCore::detail() const {
  if (fixed_) return "fixed calibration from file";
  const auto pr = calibrator_.progress();
  std::string d =
      fmt::format("{} coverage {:.0f}%, {} samples",
                  active_ ? "calibrated," : "calibrating:", pr.coverage_pct, pr.samples);
  if (active_) d += fmt::format(", heading sigma {:.2f} deg", active_->heading_uncertainty_deg);
  return d;
}

}  // namespace ecompass::calibration
