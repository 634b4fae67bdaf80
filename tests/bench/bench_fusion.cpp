// Fusion speed (issue 4 targets): EKF update < 1 us, UKF update < 10 us, a 186 s trial at
// 286 Hz (53,143 samples of gyro + accelerometer + magnetometer) processed offline < 0.3 s.
// The trial is the BROAD trial-02 excerpt (tests/data/broad) repeated to 186 s with continuous
// time, converted to body FRD; its rows are in memory, so the figure is processing time only.
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>
#include <vector>

#include "csv_table.hpp"
#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/rotation.hpp"

using namespace ecompass::fusion;

namespace {

struct Row {
  std::int64_t t_ns;
  Eigen::Vector3d gyr, acc, mag;
};

const std::vector<Row>& trial() {
  static const std::vector<Row> rows = [] {
    const auto read = ecompass::cli::read_csv(std::string(ECOMPASS_SOURCE_DIR) +
                                              "/tests/data/broad/broad_02_excerpt.csv");
    if (!read) throw std::runtime_error(read.error());
    const auto& t = *read;
    auto frd = [&](const char* x, const char* y, const char* z, std::size_t i) {
      return Eigen::Vector3d(t.column(x)[i], -t.column(y)[i], -t.column(z)[i]);
    };
    std::vector<Row> out;
    const double rate = 285.714;
    const std::size_t n = static_cast<std::size_t>(std::llround(186.0 * rate));
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = k % t.rows();
      out.push_back({static_cast<std::int64_t>(std::llround(static_cast<double>(k) / rate * 1e9)),
                     frd("gyr_x", "gyr_y", "gyr_z", i), frd("acc_x", "acc_y", "acc_z", i),
                     frd("mag_x", "mag_y", "mag_z", i)});
    }
    return out;
  }();
  return rows;
}

template <class Filter>
Filter converged_filter() {
  Filter f;
  f.initialize(quaternion_from_euler(0.1, -0.2, 1.0));
  return f;
}

template <class Filter>
void filter_step(benchmark::State& state) {
  Filter f = converged_filter<Filter>();
  const Eigen::Vector3d w(0.1, -0.2, 0.3), acc(0.5, -1.0, -9.7), mag(20.0, 5.0, 40.0);
  const double dt = 1.0 / 285.714;
  for (auto _ : state) {
    f.predict(w, dt);
    f.update_accel(acc, 0.26);
    f.update_mag_heading(mag, 11.0);
    benchmark::DoNotOptimize(f.state().orientation);
  }
}

template <class Filter>
void filter_predict(benchmark::State& state) {
  Filter f = converged_filter<Filter>();
  const Eigen::Vector3d w(0.1, -0.2, 0.3);
  for (auto _ : state) {
    f.predict(w, 0.0035);
    benchmark::DoNotOptimize(f.state().orientation);
  }
}

template <class Filter>
void filter_accel(benchmark::State& state) {
  Filter f = converged_filter<Filter>();
  const Eigen::Vector3d acc(0.5, -1.0, -9.7);
  for (auto _ : state) {
    f.set_state(converged_filter<Filter>().state());
    f.update_accel(acc, 0.26);
    benchmark::DoNotOptimize(f.state().orientation);
  }
}

template <class Filter>
void filter_mag(benchmark::State& state) {
  Filter f = converged_filter<Filter>();
  const Eigen::Vector3d mag(20.0, 5.0, 40.0);
  for (auto _ : state) {
    f.set_state(converged_filter<Filter>().state());
    f.update_mag_heading(mag, 11.0);
    benchmark::DoNotOptimize(f.state().orientation);
  }
}

// range(0): FilterKind; range(1): 1 = KF with the offline RTS smoother (`fuse --smooth`: the
// forward pass records, then the backward pass and the smoothed estimate of every row).
void whole_trial(benchmark::State& state) {
  const auto kind = static_cast<FilterKind>(state.range(0));
  const bool smooth = state.range(1) != 0;
  const std::vector<Row>& rows = trial();
  for (auto _ : state) {
    AttitudeEstimatorParams p;
    p.filter = kind;
    AttitudeEstimator est(p);
    std::vector<AttitudeEstimate> forward;
    std::vector<std::size_t> epochs;
    if (smooth) {
      est.record_for_smoothing(true, rows.size());
      forward.reserve(rows.size());
      epochs.reserve(rows.size());
    }
    double sum = 0.0;
    for (const Row& r : rows) {
      if (kind != FilterKind::kKf) est.update_gyro(r.t_ns, r.gyr);
      est.update_accel(r.t_ns, r.acc);
      est.update_mag(r.t_ns, r.mag);
      const AttitudeEstimate e = est.estimate();
      sum += e.orientation.w();
      if (smooth) {
        forward.push_back(e);
        epochs.push_back(est.smoothing_epoch());
      }
    }
    if (smooth) {
      est.smooth_estimates(forward, epochs);
      for (const AttitudeEstimate& e : forward) sum += e.orientation.w();
    }
    benchmark::DoNotOptimize(sum);
  }
  state.counters["samples"] = static_cast<double>(rows.size());
  state.SetLabel(std::string(to_string(kind)) + (smooth ? " + RTS smoother" : "") +
                 ": 186 s at 286 Hz (gyro+accel+mag+estimate per row)");
}

}  // namespace

BENCHMARK_TEMPLATE(filter_step, QuaternionEkf)->Name("ekf/predict+accel+mag");
BENCHMARK_TEMPLATE(filter_predict, QuaternionEkf)->Name("ekf/predict");
BENCHMARK_TEMPLATE(filter_accel, QuaternionEkf)->Name("ekf/update_accel");
BENCHMARK_TEMPLATE(filter_mag, QuaternionEkf)->Name("ekf/update_mag_heading");
BENCHMARK_TEMPLATE(filter_step, QuaternionUkf)->Name("ukf/predict+accel+mag");
BENCHMARK_TEMPLATE(filter_predict, QuaternionUkf)->Name("ukf/predict");
BENCHMARK_TEMPLATE(filter_accel, QuaternionUkf)->Name("ukf/update_accel");
BENCHMARK_TEMPLATE(filter_mag, QuaternionUkf)->Name("ukf/update_mag_heading");
BENCHMARK(whole_trial)
    ->Name("trial186s")
    ->Args({static_cast<int>(FilterKind::kEkf), 0})
    ->Args({static_cast<int>(FilterKind::kUkf), 0})
    ->Args({static_cast<int>(FilterKind::kKf), 0})
    ->Args({static_cast<int>(FilterKind::kKf), 1})
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
