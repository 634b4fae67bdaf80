// `ecompass calibrate`: offline magnetometer calibration of a CSV recording.
//
//   ecompass calibrate --input FILE.csv --output CALIB.json [--model auto|sphere|diag|full]
//                      [--plot FILE.svg] [--uncertainty-limit-deg 1.0]
//
// Input: CSV with a header, columns by name: mag_x,mag_y,mag_z (uT) required; acc_x,acc_y,acc_z
// (m/s^2, specific force) used when present (the dip constraint); other columns ignored.
// Output: the calibration JSON (calibration_json.hpp), m_cal = soft_iron * (m_raw - hard_iron_uT).
// Exit: 0 good; 3 poorly determined (JSON written, "quality": "poor", hint on stderr);
// 1 rejected fit or bad input (one-line reason on stderr, nothing written); 2 usage.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "atomic_file.hpp"
#include "commands.hpp"
#include "csv_checks.hpp"
#include "csv_table.hpp"
#include "ecompass/calibration/calibration_check.hpp"
#include "ecompass/calibration/calibration_json.hpp"
#include "ecompass/calibration/ellipsoid_fit.hpp"
#include "ecompass/median.hpp"
#include "svg_plot.hpp"

namespace ecompass::cli {

namespace {

struct CalibrateConfig {
  std::string input, output, model = "auto", plot;
  double uncertainty_limit_deg = 1.0;
  double min_field_uT = 10.0, max_field_uT = 100.0;
};

int fail(const std::string& message, int code = kExitFailure) {
  return report_failure("calibrate", message, code);
}

// Outline of the projection of the ellipsoid {x : |W (x - c)| = 1} onto axes (i, j).
void ellipse_outline(const Eigen::Matrix3d& w_unit, const Eigen::Vector3d& c, int i, int j,
                     std::vector<double>& xs, std::vector<double>& ys) {
  const Eigen::Matrix3d shape = (w_unit.transpose() * w_unit).inverse();  // M^-1
  Eigen::Matrix2d sub;
  sub << shape(i, i), shape(i, j), shape(j, i), shape(j, j);
  const Eigen::Matrix2d l = sub.llt().matrixL();
  for (int k = 0; k <= 180; ++k) {
    const double t = 2.0 * M_PI * k / 180.0;
    const Eigen::Vector2d p = l * Eigen::Vector2d(std::cos(t), std::sin(t));
    xs.push_back(c[i] + p.x());
    ys.push_back(c[j] + p.y());
  }
}

std::string render_plot(const std::vector<Eigen::Vector3d>& raw,
                        const calibration::FitResult& fit) {
  const auto& cal = fit.calibration;
  const Eigen::Matrix3d w_unit = cal.soft_iron / cal.field_uT;
  SvgPlot plot(1260, 470, "Magnetometer calibration: raw (blue) and calibrated (red) readings, uT");
  const char* names = "xyz";
  const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int k = 0; k < 3; ++k) {
    const int i = pairs[k][0], j = pairs[k][1];
    std::vector<double> rx, ry, cx, cy, ex, ey, ox, oy;
    for (const auto& m : raw) {
      const Eigen::Vector3d c = cal.apply(m);
      rx.push_back(m[i]);
      ry.push_back(m[j]);
      cx.push_back(c[i]);
      cy.push_back(c[j]);
    }
    ellipse_outline(w_unit, cal.hard_iron_uT, i, j, ex, ey);
    for (int t = 0; t <= 180; ++t) {
      ox.push_back(cal.field_uT * std::cos(2.0 * M_PI * t / 180.0));
      oy.push_back(cal.field_uT * std::sin(2.0 * M_PI * t / 180.0));
    }
    std::vector<double> all_x = rx, all_y = ry;
    all_x.insert(all_x.end(), ex.begin(), ex.end());
    all_x.insert(all_x.end(), ox.begin(), ox.end());
    all_y.insert(all_y.end(), ey.begin(), ey.end());
    all_y.insert(all_y.end(), oy.begin(), oy.end());
    SvgPlot::Panel panel;
    panel.x = 20 + 410.0 * k;
    panel.y = 40;
    panel.width = 390;
    panel.height = 390;
    SvgPlot::range(all_x, panel.x_min, panel.x_max);
    SvgPlot::range(all_y, panel.y_min, panel.y_max);
    panel.equal_aspect = true;
    panel.title = std::string(1, names[i]) + "-" + names[j] + " projection";
    panel.x_label = std::string("m_") + names[i] + " (uT)";
    panel.y_label = std::string("m_") + names[j] + " (uT)";
    const int p = plot.add_panel(panel);
    const bool legend = k == 0;
    plot.points(p, rx, ry, "#1f77b4", 1.2, legend ? "raw" : "");
    plot.line(p, ex, ey, "#08306b", 1.5, legend ? "fitted ellipsoid" : "");
    plot.points(p, cx, cy, "#d62728", 1.2, legend ? "calibrated" : "");
    plot.line(p, ox, oy, "#2ca02c", 1.5, legend ? "circle |B| = field" : "");
  }
  return plot.str();
}

// The fit's parameters from --model, --uncertainty-limit-deg and the field bounds.
Expected<calibration::EllipsoidFit::Params> make_fit_params(const CalibrateConfig& cfg) {
  calibration::EllipsoidFit::Params params;
  if (!calibration::parse_model(cfg.model, params.model))
    return Unexpected("--model must be auto, sphere, diag or full");
  if (!(cfg.uncertainty_limit_deg > 0.0 && cfg.uncertainty_limit_deg <= 180.0))
    return Unexpected("--uncertainty-limit-deg must be in (0, 180]");
  const calibration::CalibrationLimits limits;  // what every loader of the result accepts
  if (!(cfg.min_field_uT >= limits.min_field_uT && cfg.min_field_uT < cfg.max_field_uT &&
        cfg.max_field_uT <= limits.max_field_uT)) {
    return Unexpected(
        fmt::format("--min-field-uT and --max-field-uT must satisfy {:g} <= min < max <= {:g}",
                    limits.min_field_uT, limits.max_field_uT));
  }
  params.heading_uncertainty_limit_deg = cfg.uncertainty_limit_deg;
  params.min_field_uT = cfg.min_field_uT;
  params.max_field_uT = cfg.max_field_uT;
  return params;
}

// No output may overwrite the input, nor the plot the JSON.
Expected<void> check_output_paths(const CalibrateConfig& cfg) {
  if (auto e = check_not_same_file(cfg.input, "--input", cfg.output, "--output"); !e) return e;
  if (cfg.plot.empty()) return {};
  if (auto e = check_not_same_file(cfg.input, "--input", cfg.plot, "--plot"); !e) return e;
  if (cfg.plot == cfg.output) return Unexpected("--plot and --output name the same file");
  return {};
}

struct Readings {
  std::vector<Eigen::Vector3d> mag, acc;  // acc empty without accelerometer columns
  std::vector<std::size_t> lines;         // of each mag reading in the input
  std::size_t skipped = 0;                // rows without a magnetometer sample
};

// A reading whose strength is over kSpikeFactor times the recording's median, or under its
// 1/kSpikeFactor, is a spike (a bus glitch, a unit error on one row), not a field any
// calibration could explain: one such row pulls a least-squares ellipsoid far enough to make
// the fit fail or come out poor without saying why. Refused, naming the row.
constexpr double kSpikeFactor = 10.0;
Expected<void> check_spikes(const CalibrateConfig& cfg, const Readings& r) {
  if (r.mag.empty()) return {};
  std::vector<double> norms;
  for (const auto& m : r.mag) norms.push_back(m.norm());
  const double median = median_of(norms);
  for (std::size_t i = 0; i < norms.size(); ++i) {
    if (!(norms[i] <= kSpikeFactor * median && norms[i] * kSpikeFactor >= median))
      return Unexpected(fmt::format(
          "{}:{}: |B| {:.4g} uT against the recording's median {:.4g} uT (more than {:g} times "
          "apart): a spike or a unit error on this row; remove it",
          cfg.input, r.lines[i], norms[i], median, kSpikeFactor));
  }
  return {};
}

// 1 present, 0 absent (all three cells empty), -1 malformed (partly empty or NaN).
int read_vector(const CsvTable& t, const char* x, const char* y, const char* z, std::size_t r,
                Eigen::Vector3d& v) {
  v = {t.column(x)[r], t.column(y)[r], t.column(z)[r]};
  const int n = std::isnan(v.x()) + std::isnan(v.y()) + std::isnan(v.z());
  return n == 0 ? 1 : (n == 3 ? 0 : -1);
}

// A row whose three magnetometer cells are all empty is a time step without a magnetometer
// sample (as `ecompass decode` writes them) and is skipped; a partly empty or NaN vector is an
// error naming its line. The same for the accelerometer, whose absence on a row only means that
// row carries no gravity reference.
Expected<Readings> read_readings(const CalibrateConfig& cfg) {
  const auto read = read_csv(cfg.input);
  if (!read) return Unexpected(read.error());
  const CsvTable& t = *read;
  const std::string missing = t.missing({"mag_x", "mag_y", "mag_z"});
  if (!missing.empty()) return Unexpected(cfg.input + ": missing column(s) " + missing);
  const bool with_accel = t.missing({"acc_x", "acc_y", "acc_z"}).empty();
  // Rows out of time order fitted as well, but the heading uncertainty, which follows the
  // readings in order, came out 9 times too small (shuffled rows: 0.095 deg "good" for 0.8).
  if (auto increasing = check_time_increases(cfg.input, t); !increasing)
    return Unexpected(increasing.error());
  std::vector<SensorColumns> sensors = {magnetometer_columns()};
  if (with_accel) sensors.push_back(accelerometer_columns());
  if (auto bounded = check_value_bounds(cfg.input, t, sensors); !bounded)
    return Unexpected(bounded.error());
  Readings out;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    Eigen::Vector3d m, a;
    const int has_mag = read_vector(t, "mag_x", "mag_y", "mag_z", r, m);
    if (has_mag < 0)
      return Unexpected(cfg.input + ":" + std::to_string(t.lines[r]) +
                        ": mag_x,mag_y,mag_z partly empty or NaN");
    if (has_mag == 0) {
      ++out.skipped;
      continue;
    }
    if (with_accel && read_vector(t, "acc_x", "acc_y", "acc_z", r, a) < 0)
      return Unexpected(cfg.input + ":" + std::to_string(t.lines[r]) +
                        ": acc_x,acc_y,acc_z partly empty or NaN");
    out.mag.push_back(m);
    out.lines.push_back(t.lines[r]);
    if (with_accel) out.acc.push_back(a);
  }
  if (auto spikes = check_spikes(cfg, out); !spikes) return Unexpected(spikes.error());
  return out;
}

calibration::MagCalibrationFile to_file(const calibration::FitResult& fit) {
  calibration::MagCalibrationFile out;
  out.hard_iron_uT = fit.calibration.hard_iron_uT;
  out.soft_iron = fit.calibration.soft_iron;
  out.field_uT = fit.calibration.field_uT;
  out.dip_deg = fit.metrics.dip_deg;
  out.fit_error_pct = fit.metrics.fit_error_pct;
  out.coverage_pct = fit.metrics.coverage_pct;
  out.heading_uncertainty_deg = fit.metrics.heading_uncertainty_deg;
  out.model = calibration::to_string(fit.model);
  out.samples = fit.metrics.samples;
  out.quality = calibration::to_string(fit.quality);
  out.hint = fit.hint;
  out.reason = fit.reason;
  return out;
}

// Both outputs are staged first: a plot that cannot be written leaves the JSON untouched too.
Expected<void> write_outputs(const CalibrateConfig& cfg, const calibration::MagCalibrationFile& out,
                             const std::vector<Eigen::Vector3d>& mag,
                             const calibration::FitResult& fit) {
  OutputFiles outputs;
  if (auto err = outputs.stage(cfg.output, calibration::calibration_to_json(out)); !err) return err;
  if (!cfg.plot.empty()) {
    if (auto err = outputs.stage(cfg.plot, render_plot(mag, fit)); !err) return err;
  }
  return outputs.commit();
}

int run_calibrate(const CalibrateConfig& cfg) {
  const auto params = make_fit_params(cfg);
  if (!params) return fail(params.error(), kExitUsage);  // an option's value
  if (auto paths = check_output_paths(cfg); !paths) return fail(paths.error());
  const auto readings = read_readings(cfg);
  if (!readings) return fail(readings.error());
  if (readings->skipped > 0) {
    std::fprintf(stderr, "ecompass calibrate: %zu rows without a magnetometer sample skipped\n",
                 readings->skipped);
  }
  const calibration::FitResult fit =
      calibration::EllipsoidFit(*params).fit(readings->mag, readings->acc);
  if (!fit.accepted()) return fail("rejected: " + fit.reason);
  // What every loader would refuse is not written (--min/--max-field-uT beyond the loaders' range).
  if (auto problem = calibration::check_calibration(fit.calibration); !problem.empty()) {
    return fail("rejected: the fitted calibration is implausible: " + problem);
  }
  const calibration::MagCalibrationFile out = to_file(fit);
  if (auto written = write_outputs(cfg, out, readings->mag, fit); !written)
    return fail(written.error());
  // Without accelerometer columns there is no gravity to measure the dip against.
  const std::string dip =
      std::isfinite(out.dip_deg) ? fmt::format("dip {:.2f} deg", out.dip_deg) : "dip not measured";
  std::printf(
      "model %s, field %.2f uT, %s, fit error %.2f %%, coverage %.0f %%, heading "
      "uncertainty %.3f deg, %s\n",
      out.model.c_str(), out.field_uT, dip.c_str(), out.fit_error_pct, out.coverage_pct,
      out.heading_uncertainty_deg, out.quality.c_str());
  if (fit.quality == calibration::Quality::kPoor) {
    std::fprintf(stderr,
                 "ecompass calibrate: poorly determined (heading uncertainty %.3g deg, fit error "
                 "%.3g %%): %s\n",
                 out.heading_uncertainty_deg, out.fit_error_pct, fit.hint.c_str());
    return kExitPoorQuality;
  }
  return kExitOk;
}

}  // namespace

void add_calibrate_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<CalibrateConfig>();
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "Fit hard and soft iron to a magnetometer recording (exit 3: poorly determined)");
  sub->add_option("--input", cfg->input,
                  "CSV with mag_x,mag_y,mag_z (uT) [, acc_x,acc_y,acc_z (m/s^2)]")
      ->required();
  sub->add_option("--output", cfg->output, "calibration JSON to write")->required();
  sub->add_option("--model", cfg->model, "auto|sphere|diag|full")->capture_default_str();
  sub->add_option("--plot", cfg->plot, "SVG of raw and calibrated readings in three projections");
  sub->add_option("--uncertainty-limit-deg", cfg->uncertainty_limit_deg,
                  "predicted 1-sigma heading error above which the fit is poor")
      ->capture_default_str();
  sub->add_option("--min-field-uT", cfg->min_field_uT, "smallest plausible field strength")
      ->capture_default_str();
  sub->add_option("--max-field-uT", cfg->max_field_uT, "largest plausible field strength")
      ->capture_default_str();
  sub->callback([cfg, &command] { command.run = [cfg] { return run_calibrate(*cfg); }; });
}

}  // namespace ecompass::cli
