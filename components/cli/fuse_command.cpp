// `ecompass fuse`: offline fusion of a CSV recording with the same AttitudeEstimator the DDS
// fusion component runs, so offline and live give the same numbers for the same input.
//
//   ecompass fuse --input IN.csv --output OUT.csv [--calibration CALIB.json]
//                 [--filter kf|ekf|ukf] [--smooth] [--declination-deg D] [--plot FILE.svg]
//                 [--param NAME=VALUE ...]
//
// Input (header, columns by name, body FRD): t_s (s), acc_x,acc_y,acc_z (m/s^2 specific force),
// mag_x,mag_y,mag_z (uT), optional gyr_x,gyr_y,gyr_z (rad/s), optional truth qw,qx,qy,qz (plot).
// Output: one row per input row, t_s,heading_deg,pitch_deg,roll_deg,qw,qx,qy,qz,
// heading_sigma_deg,flags; q rotates body vectors into NED; heading and q are referenced to true
// north when --declination-deg is given, else to magnetic north. flags = HEADING_FLAG_* bits.
// --smooth (KF only): offline Rauch-Tung-Striebel smoothing (fusion/rts_smoother.hpp): the forward
// KF runs over the whole file recording its predictions, then a backward pass gives every row the
// estimate conditioned on all samples (no lag; not causal, so not what the live component
// outputs). Same output format; sigma and the INITIALIZING/GIMBAL flags from the smoothed state.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv_checks.hpp"
#include "csv_table.hpp"
#include "ecompass/calibration/calibration_json.hpp"
#include "ecompass/decimal_number.hpp"
#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/estimator_param_names.hpp"
#include "ecompass/fusion/fusion_core.hpp"
#include "ecompass/fusion/rotation.hpp"
#include "ecompass/median.hpp"
#include "param_options.hpp"
#include "svg_plot.hpp"
#include "time_text.hpp"

namespace ecompass::cli {

namespace {

struct FuseConfig {
  std::string input, output, calibration, filter, plot;
  std::optional<double> declination_deg;
  std::vector<std::string> params;  // --param NAME=VALUE
  bool smooth = false;
};

// A gap is an interval this many times the median sample interval.
constexpr double kGapFactor = 10.0;

const std::vector<std::string> kAccel = accelerometer_columns().names;
const std::vector<std::string> kMag = magnetometer_columns().names;
const std::vector<std::string> kGyro = gyroscope_columns().names;
const std::vector<std::string> kTruth = {"qw", "qx", "qy", "qz"};

int fail(const std::string& message, int code = kExitFailure) {
  return report_failure("fuse", message, code);
}

Eigen::Vector3d row_vector(const CsvTable& t, const std::vector<std::string>& names,
                           std::size_t i) {
  return Eigen::Vector3d(t.column(names[0])[i], t.column(names[1])[i], t.column(names[2])[i]);
}

std::string line_of(const CsvTable& t, std::size_t row) {
  return std::to_string(t.lines[row]);
}

// The SVG of heading, pitch and roll over time (seconds since the first row, so an epoch-based
// t_s still plots with its detail).
std::string render_plot(const FuseConfig& cfg, const CsvTable& t,
                        const std::vector<std::vector<double>>& out,
                        const std::vector<std::int64_t>& t_ns) {
  SvgPlot plot(900, 780, "ecompass fuse: " + cfg.input);
  std::vector<double> ts(t_ns.size());
  for (std::size_t i = 0; i < ts.size(); ++i)
    ts[i] = static_cast<double>(t_ns[i] - t_ns.front()) * 1e-9;
  const bool truth = t.missing(kTruth).empty();
  std::vector<double> th, tp, tr;
  if (truth) {
    for (std::size_t i = 0; i < t.rows(); ++i) {
      const Eigen::Quaterniond q(t.column("qw")[i], t.column("qx")[i], t.column("qy")[i],
                                 t.column("qz")[i]);
      if (!q.coeffs().allFinite() || q.norm() == 0.0) {
        th.push_back(std::numeric_limits<double>::quiet_NaN()),
            tp.push_back(std::numeric_limits<double>::quiet_NaN()),
            tr.push_back(std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      const fusion::EulerAngles e = fusion::euler_from_quaternion(q.normalized());
      th.push_back(e.heading * fusion::kRadToDeg);
      tp.push_back(e.pitch * fusion::kRadToDeg);
      tr.push_back(e.roll * fusion::kRadToDeg);
    }
  }
  const char* names[3] = {"heading (deg)", "pitch (deg)", "roll (deg)"};
  const std::vector<double>* truth_series[3] = {&th, &tp, &tr};
  for (int k = 0; k < 3; ++k) {
    SvgPlot::Panel p;
    p.x = 60;
    p.y = 40 + k * 245.0;
    p.width = 800;
    p.height = 200;
    SvgPlot::range(ts, p.x_min, p.x_max, 0.0);
    if (k == 0) {
      p.y_min = 0, p.y_max = 360;
    } else {
      std::vector<double> all = out[k == 1 ? 2 : 3];
      if (truth) all.insert(all.end(), truth_series[k]->begin(), truth_series[k]->end());
      SvgPlot::range(all, p.y_min, p.y_max);
    }
    p.title = names[k];
    p.x_label = "t since the first row (s)";
    p.y_label = names[k];
    const int id = plot.add_panel(p);
    const std::vector<double>& est = out[k == 0 ? 1 : (k == 1 ? 2 : 3)];
    if (truth) plot.points(id, ts, *truth_series[k], "#999999", 0.8, "truth");
    // Heading wraps at 0/360: points, not a line, so the wrap does not draw a vertical stroke.
    if (k == 0)
      plot.points(id, ts, est, "#1f77b4", 0.8, "estimate");
    else
      plot.line(id, ts, est, "#1f77b4", 1.0, "estimate");
  }
  return plot.str();
}

// Row i of the output columns (see the header in run_fuse) from estimate e.
void set_output_row(std::vector<std::vector<double>>& out, std::size_t i, double t_s,
                    const fusion::AttitudeEstimate& e) {
  const bool true_north = std::isfinite(e.true_heading_deg);
  out[0][i] = t_s;
  out[1][i] = true_north ? e.true_heading_deg : e.magnetic_heading_deg;
  out[2][i] = e.pitch_deg;
  out[3][i] = e.roll_deg;
  out[4][i] = e.orientation.w();
  out[5][i] = e.orientation.x();
  out[6][i] = e.orientation.y();
  out[7][i] = e.orientation.z();
  out[8][i] = e.heading_sigma_deg;
  out[9][i] = static_cast<double>(e.flags);
}

// The columns fuse needs (the gyroscope's all or none) and at least one row; the value is
// whether the gyroscope's are there.
Expected<bool> check_columns(const FuseConfig& cfg, const CsvTable& t) {
  std::vector<std::string> required = {"t_s"};
  required.insert(required.end(), kAccel.begin(), kAccel.end());
  required.insert(required.end(), kMag.begin(), kMag.end());
  if (const std::string missing = t.missing(required); !missing.empty())
    return Unexpected(cfg.input + ": missing column(s): " + missing);
  const std::string gyro_missing = t.missing(kGyro);
  const bool have_gyro = gyro_missing.empty();
  const auto gyro_present = std::count_if(
      kGyro.begin(), kGyro.end(), [&](const std::string& n) { return t.find(n).has_value(); });
  if (gyro_present > 0 && !have_gyro)
    return Unexpected(cfg.input + ": incomplete gyroscope columns, missing: " + gyro_missing);
  if (t.rows() == 0) return Unexpected(cfg.input + ": no data rows");
  return have_gyro;
}

// The estimator's parameters from --filter (default: EKF with a gyroscope, KF without), --param
// and --declination-deg.
Expected<fusion::AttitudeEstimatorParams> make_params(const FuseConfig& cfg, bool have_gyro) {
  fusion::AttitudeEstimatorParams params;
  params.filter = have_gyro ? fusion::FilterKind::kEkf : fusion::FilterKind::kKf;
  if (!cfg.filter.empty()) {
    const auto kind = fusion::parse_filter_kind(cfg.filter);
    if (!kind) return Unexpected("--filter must be kf, ekf or ukf, not '" + cfg.filter + "'");
    if (*kind != fusion::FilterKind::kKf && !have_gyro)
      return Unexpected("--filter " + cfg.filter +
                        " needs gyroscope columns gyr_x,gyr_y,gyr_z, which " + cfg.input +
                        " does not have (use --filter kf)");
    params.filter = *kind;
  }
  if (const std::string err = fusion::apply_estimator_params(params, cfg.params); !err.empty())
    return Unexpected(err);
  if (cfg.declination_deg) {
    if (!std::isfinite(*cfg.declination_deg) || std::abs(*cfg.declination_deg) > 180.0)
      return Unexpected("--declination-deg must be within [-180, 180]");
    params.declination_deg = *cfg.declination_deg;
  }
  return params;
}

// --smooth is the linear KF's RTS pass: a usage error with another filter.
int refuse_smooth(const FuseConfig& cfg, fusion::FilterKind filter) {
  std::fprintf(
      stderr,
      "ecompass fuse: --smooth works with --filter kf only, not %s: the smoother is the RTS "
      "backward pass of the linear KF (no error-state smoother for the quaternion EKF/UKF)%s\n",
      std::string(fusion::to_string(filter)).c_str(),
      cfg.filter.empty() ? " (ekf is the default with gyroscope columns; add --filter kf)" : "");
  return kExitUsage;
}

// No output may overwrite an input, nor the plot the CSV.
Expected<void> check_output_paths(const FuseConfig& cfg) {
  for (const auto& [output, option] :
       {std::pair{cfg.output, "--output"}, std::pair{cfg.plot, "--plot"}}) {
    for (const auto& [input, in_option] :
         {std::pair{cfg.input, "--input"}, std::pair{cfg.calibration, "--calibration"}}) {
      if (auto e = check_not_same_file(input, in_option, output, option); !e)
        return Unexpected(e.error());
    }
  }
  if (!cfg.plot.empty() && cfg.plot == cfg.output)
    return Unexpected("--plot and --output name the same file");
  return {};
}

// Time (README, "Time rules"): exact ns from the text, in range (read_csv), strictly
// increasing (check_time_increases), no gaps (an interval over kGapFactor x the median), and a
// median interval the live fusion would not call stale: t_s in milliseconds (x 1000) used to
// give headings 100 deg off, exit 0.
Expected<void> check_times(const FuseConfig& cfg, const CsvTable& t) {
  if (auto increasing = check_time_increases(cfg.input, t); !increasing) return increasing;
  const std::vector<std::int64_t>& t_ns = t.times_ns.at("t_s");
  if (t.rows() <= 2) return {};
  std::vector<double> dts(t.rows() - 1);
  for (std::size_t i = 1; i < t.rows(); ++i)
    dts[i - 1] = static_cast<double>(t_ns[i] - t_ns[i - 1]) * 1e-9;
  const double median = median_of(dts);
  const double stale_after = fusion::FusionCoreParams{}.stale_after_s;
  if (median > stale_after)
    return Unexpected(fmt::format(
        "{}: the median interval between rows is {:g} s, longer than the {:g} s after which the "
        "live fusion calls an input stale; t_s is in seconds (is it in milliseconds?)",
        cfg.input, median, stale_after));
  for (std::size_t i = 0; i < dts.size(); ++i) {
    if (dts[i] > kGapFactor * median)
      return Unexpected(cfg.input + ":" + line_of(t, i + 1) + ": gap of " + std::to_string(dts[i]) +
                        " s in t_s (median sample interval " + std::to_string(median) + " s)");
  }
  return {};
}

// Sensors whose every sample is NaN cannot be "skipped": the input is unusable.
Expected<void> check_sensors_have_values(const FuseConfig& cfg, const CsvTable& t, bool have_gyro) {
  std::vector<std::string> used = kAccel;
  used.insert(used.end(), kMag.begin(), kMag.end());
  if (have_gyro) used.insert(used.end(), kGyro.begin(), kGyro.end());
  for (const std::string& name : used) {
    const std::vector<double>& c = t.column(name);
    if (std::none_of(c.begin(), c.end(), [](double v) { return std::isfinite(v); }))
      return Unexpected(cfg.input + ": column " + name + " has no numeric value");
  }
  return {};
}

// The output columns (header in write_outputs) and the rows with a NaN sensor value.
struct FusedRows {
  std::vector<std::vector<double>> out;
  std::size_t nan_rows = 0, first_nan_row = 0;
};

// Every row through the estimator (gyro, accel, then the calibrated mag, as the live component
// feeds one instant); with --smooth the forward estimates are smoothed in place afterwards.
// A filter whose state stops being finite (a --param outside its working range) is an error
// naming the row, never a file of empty rows.
Expected<FusedRows> fuse_rows(
    const FuseConfig& cfg, const CsvTable& t, bool have_gyro,
    const fusion::AttitudeEstimatorParams& params,
    const std::optional<calibration::MagCalibrationFile>& mag_calibration) {
  fusion::AttitudeEstimator estimator(params);
  if (mag_calibration)
    estimator.set_magnetic_reference(mag_calibration->field_uT, mag_calibration->dip_deg);
  if (cfg.smooth) estimator.record_for_smoothing(true, t.rows());
  const std::vector<std::int64_t>& t_ns = t.times_ns.at("t_s");
  const std::vector<double>& ts = t.column("t_s");
  FusedRows r;
  r.out.assign(10, std::vector<double>(t.rows()));
  // With --smooth: each row's forward estimate and its epoch in the KF history.
  std::vector<fusion::AttitudeEstimate> estimates;
  std::vector<std::size_t> epochs;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    bool row_nan = false;
    if (have_gyro) {
      const Eigen::Vector3d w = row_vector(t, kGyro, i);
      row_nan |= !w.allFinite();
      estimator.update_gyro(t_ns[i], w);
    }
    const Eigen::Vector3d f = row_vector(t, kAccel, i);
    row_nan |= !f.allFinite();
    estimator.update_accel(t_ns[i], f);
    Eigen::Vector3d m = row_vector(t, kMag, i);
    row_nan |= !m.allFinite();
    if (mag_calibration && m.allFinite()) m = mag_calibration->apply(m);
    estimator.update_mag(t_ns[i], m);
    if (row_nan && r.nan_rows++ == 0) r.first_nan_row = i;
    const fusion::AttitudeEstimate e = estimator.estimate();
    if (e.diverged)
      return Unexpected(cfg.input + ":" + line_of(t, i) +
                        ": the filter's state became non-finite here, or its variances did (its "
                        "parameters are outside the range it works in; check the --param values)");
    if (cfg.smooth) {
      estimates.push_back(e);
      epochs.push_back(estimator.smoothing_epoch());
    } else {
      set_output_row(r.out, i, ts[i], e);
    }
  }
  if (cfg.smooth) {
    estimator.smooth_estimates(estimates, epochs);
    for (std::size_t i = 0; i < t.rows(); ++i) set_output_row(r.out, i, ts[i], estimates[i]);
  }
  return r;
}

// How many rows were flagged disturbed, said once (a calibration that does not fit the recording,
// or iron beside it, shows here first; the per-row flags alone went unnoticed).
void print_disturbances(const std::vector<double>& flags) {
  std::size_t mag = 0, accel = 0;
  for (double f : flags) {
    const auto bits = static_cast<std::uint32_t>(f);
    mag += (bits & fusion::kFlagMagDisturbed) != 0;
    accel += (bits & fusion::kFlagAccelDisturbed) != 0;
  }
  if (mag == 0 && accel == 0) return;
  const double n = static_cast<double>(std::max<std::size_t>(flags.size(), 1));
  std::fprintf(stderr,
               "ecompass fuse: MAG_DISTURBED on %zu rows (%.0f %%), ACCEL_DISTURBED on %zu (%.0f "
               "%%)%s\n",
               mag, 100.0 * static_cast<double>(mag) / n, accel,
               100.0 * static_cast<double>(accel) / n,
               2 * mag > flags.size()
                   ? ": the field is mostly not the expected one (check --calibration, or iron)"
                   : "");
}

// The CSV and the plot, both staged first: a plot that cannot be written leaves the CSV
// untouched too.
Expected<void> write_outputs(const FuseConfig& cfg, const CsvTable& t, const FusedRows& rows) {
  const std::vector<std::string> header = {
      "t_s", "heading_deg", "pitch_deg", "roll_deg",          "qw",
      "qx",  "qy",          "qz",        "heading_sigma_deg", "flags"};
  const std::vector<std::int64_t>& t_ns = t.times_ns.at("t_s");
  OutputFiles outputs;
  if (auto err = outputs.stage(cfg.output, format_csv(header, rows.out, 10, {{0, t_ns}})); !err)
    return err;
  if (!cfg.plot.empty()) {
    if (auto err = outputs.stage(cfg.plot, render_plot(cfg, t, rows.out, t_ns)); !err) return err;
  }
  return outputs.commit();
}

int run_fuse(const FuseConfig& cfg) {
  const auto read = read_csv(cfg.input);
  if (!read) return fail(read.error());
  const CsvTable& t = *read;
  const auto have_gyro = check_columns(cfg, t);
  if (!have_gyro) return fail(have_gyro.error());
  const auto params = make_params(cfg, *have_gyro);
  if (!params) return fail(params.error(), kExitUsage);  // an option's value
  if (cfg.smooth && params->filter != fusion::FilterKind::kKf)
    return refuse_smooth(cfg, params->filter);
  if (auto paths = check_output_paths(cfg); !paths) return fail(paths.error());
  if (auto times = check_times(cfg, t); !times) return fail(times.error());
  std::optional<calibration::MagCalibrationFile> mag_calibration;
  if (!cfg.calibration.empty()) {
    auto loaded = calibration::load_calibration_json(cfg.calibration);
    if (!loaded) return fail(loaded.error());
    mag_calibration = *std::move(loaded);
    if (mag_calibration->quality == "poor")
      std::fprintf(stderr,
                   "ecompass fuse: warning: %s is rated poor (fit error %.1f %%, coverage %.0f "
                   "%%%s%s): headings may be off by more than heading_sigma_deg says\n",
                   cfg.calibration.c_str(), mag_calibration->fit_error_pct,
                   mag_calibration->coverage_pct, mag_calibration->hint.empty() ? "" : "; ",
                   mag_calibration->hint.c_str());
  }
  if (auto valued = check_sensors_have_values(cfg, t, *have_gyro); !valued)
    return fail(valued.error());
  std::vector<SensorColumns> sensors = {accelerometer_columns(), magnetometer_columns()};
  if (*have_gyro) sensors.push_back(gyroscope_columns());
  if (auto bounded = check_value_bounds(cfg.input, t, sensors); !bounded)
    return fail(bounded.error());

  const auto fused = fuse_rows(cfg, t, *have_gyro, *params, mag_calibration);
  if (!fused) return fail(fused.error());
  const FusedRows& rows = *fused;
  if (rows.nan_rows > 0)
    std::fprintf(
        stderr,
        "ecompass fuse: %zu row(s) with NaN sensor values (first at %s:%s): skipped by the "
        "filter (predict only) and flagged\n",
        rows.nan_rows, cfg.input.c_str(), line_of(t, rows.first_nan_row).c_str());
  if (auto written = write_outputs(cfg, t, rows); !written) return fail(written.error());
  print_disturbances(rows.out[9]);
  std::fprintf(stderr, "ecompass fuse: %zu rows, filter %s%s%s -> %s\n", t.rows(),
               std::string(fusion::to_string(params->filter)).c_str(),
               params->filter != fusion::FilterKind::kKf ? ""
               : *have_gyro                              ? " (gyroscope columns not used)"
                                                         : " (no gyroscope)",
               cfg.smooth ? ", RTS-smoothed (offline)" : "", cfg.output.c_str());
  return kExitOk;
}

}  // namespace

void add_fuse_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<FuseConfig>();
  auto* sub = app.add_subcommand(
      "fuse",
      "Offline fusion of a CSV recording: heading, pitch, roll, quaternion, uncertainty, flags");
  sub->add_option(
         "--input", cfg->input,
         "Input CSV: t_s, acc_x..z (m/s^2), mag_x..z (uT), optional gyr_x..z (rad/s), body FRD")
      ->required();
  sub->add_option(
         "--output", cfg->output,
         "Output CSV: t_s,heading_deg,pitch_deg,roll_deg,qw,qx,qy,qz,heading_sigma_deg,flags")
      ->required();
  sub->add_option("--calibration", cfg->calibration,
                  "Magnetometer calibration JSON of `ecompass calibrate`");
  sub->add_option("--filter", cfg->filter,
                  "kf, ekf or ukf (default: ekf with gyroscope columns, kf without)");
  sub->add_flag(
      "--smooth", cfg->smooth,
      "Offline post-processing (KF only): Rauch-Tung-Striebel smoothing over the whole file, "
      "no lag but not causal (default: the causal filter the live component runs)");
  sub->add_option("--declination-deg", cfg->declination_deg,
                  "Magnetic declination, east positive: output true heading (default: magnetic)");
  sub->add_option("--plot", cfg->plot, "Write an SVG of heading, pitch and roll over time");
  add_param_options(*sub, cfg->params);
  sub->callback([cfg, &command] { command.run = [cfg] { return run_fuse(*cfg); }; });
}

}  // namespace ecompass::cli
