// Calibration benchmarks (issue 3): 10-parameter algebraic fit of 10,000 samples (target < 1 ms)
// and with geometric refinement (target < 10 ms); also the complete EllipsoidFit pipeline.
#include <benchmark/benchmark.h>

#include "../unit/calibration_sim.hpp"
#include "ecompass/calibration/algebraic_fit.hpp"
#include "ecompass/calibration/ellipsoid_fit.hpp"
#include "ecompass/calibration/geometric_refinement.hpp"

using namespace ecompass::calibration;
using namespace ecompass::calibration::testing;

namespace {

const SimData& data10k() {
  static const SimData d = [] {
    SimCase c = random_case(5, Coverage::kSphere);
    c.samples = 10000;
    return simulate(c);
  }();
  return d;
}

void BM_AlgebraicFit10Param_10k(benchmark::State& state) {
  const auto& d = data10k();
  for (auto _ : state) {
    auto e = fit_ellipsoid_li_griffiths(d.mag);
    benchmark::DoNotOptimize(e);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(d.mag.size()));
}
BENCHMARK(BM_AlgebraicFit10Param_10k)->Unit(benchmark::kMillisecond);

void BM_AlgebraicPlusRefinement_10k(benchmark::State& state) {
  const auto& d = data10k();
  for (auto _ : state) {
    auto e = fit_ellipsoid_li_griffiths(d.mag);
    GeometricProblem p;
    p.points = &d.mag;
    p.model = Model::kFull;
    p.sigma_unit = 0.01;
    GeometricEstimate g;
    g.ellipsoid = *e;
    auto r = refine_geometric(p, g);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_AlgebraicPlusRefinement_10k)->Unit(benchmark::kMillisecond);

void BM_AlgebraicPlusRefinementWithDip_10k(benchmark::State& state) {
  const auto& d = data10k();
  std::vector<Eigen::Vector3d> down;
  for (const auto& a : d.accel) down.push_back(-a.normalized());
  for (auto _ : state) {
    auto e = fit_ellipsoid_li_griffiths(d.mag);
    GeometricProblem p;
    p.points = &d.mag;
    p.down = &down;
    p.model = Model::kFull;
    p.with_dip = true;
    p.sigma_unit = 0.01;
    GeometricEstimate g;
    g.ellipsoid = *e;
    g.dip_rad = 0.5;
    auto r = refine_geometric(p, g);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_AlgebraicPlusRefinementWithDip_10k)->Unit(benchmark::kMillisecond);

// The whole pipeline (three models, several first guesses, bootstrap) on 1,000 samples.
void BM_EllipsoidFitPipeline_1k(benchmark::State& state) {
  SimCase c = random_case(5, Coverage::kTilt60);
  c.samples = 1000;
  const SimData d = simulate(c);
  for (auto _ : state) {
    auto r = EllipsoidFit().fit(d.mag, d.accel);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_EllipsoidFitPipeline_1k)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
