// bench_transport: decode throughput of the transport layer on one core (issue 5 target:
// >= 1,000,000 frames/s). Frames of the reference module (deploy/can), classic and FD variants,
// encoded once by SampleEncoder; the benchmark runs SampleDecoder::decode (CRC, alive counter,
// DBC extraction, unit conversion, mounting rotation) over them in a loop. Also: candump line
// parsing, and the raw DBC signal codec.
//
//   build/bin/bench_transport [--benchmark_filter=...]
// items_per_second in the output = frames/s.
#include <benchmark/benchmark.h>

#include <sstream>

#include "ecompass/transport/candump.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"

using namespace ecompass::transport;

namespace {

const std::string kCanDir = std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/";

struct Setup {
  DbcDatabase dbc;
  Mapping mapping;
  std::vector<CanFrame> frames;
};

// 4096 frames: counters advance as on a real bus, so every frame passes the E2E checks.
Setup make(const std::string& variant) {
  Setup s;
  auto d = load_dbc(kCanDir + "ecompass_module_" + variant + ".dbc");
  auto m = load_mapping(kCanDir + "ecompass_module_" + variant + ".yaml");
  if (!d || !m) throw std::runtime_error(d.error() + m.error());
  s.dbc = *d;
  s.mapping = *m;
  auto enc = SampleEncoder::create(s.dbc, s.mapping);
  BodyValues v;
  v.mag = Eigen::Vector3d(20, -3, 40);
  v.accel = Eigen::Vector3d(0.1, 0.2, -9.8);
  v.gyro = Eigen::Vector3d(0.01, 0.02, 0.03);
  std::int64_t t = 1'700'000'000'000'000'000;
  while (s.frames.size() < 4096) {
    for (const auto& name : enc->message_names()) {
      s.frames.push_back(enc->encode(name, v, t));
      t += 1'000'000;
    }
  }
  return s;
}

void decode_loop(benchmark::State& state, const std::string& variant) {
  Setup s = make(variant);
  auto dec = SampleDecoder::create(s.dbc, s.mapping);
  std::vector<SensorSample> out;
  out.reserve(16);
  std::size_t i = 0;
  // The loop wraps around the 4096 frames, where the alive counters would repeat: the decoder
  // is reset at each wrap (once per 4096 frames, negligible).
  for (auto _ : state) {
    out.clear();
    benchmark::DoNotOptimize(dec->decode(s.frames[i], out));
    benchmark::DoNotOptimize(out.data());
    if (++i == s.frames.size()) {
      i = 0;
      dec->reset();
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  const DecoderCounters c = dec->counters();
  state.counters["rejected"] = static_cast<double>(c.rejected());
}

void BM_SampleDecoderClassic(benchmark::State& state) {
  decode_loop(state, "classic");
}
void BM_SampleDecoderFd(benchmark::State& state) {
  decode_loop(state, "fd");
}

void BM_CandumpParseLine(benchmark::State& state) {
  Setup s = make("classic");
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < 1024; ++i) lines.push_back(format_candump_line(s.frames[i], "can0"));
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(parse_candump_line(lines[i]));
    i = (i + 1) & 1023;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

void BM_DbcDecodeMessageMap(benchmark::State& state) {
  // The generic name -> value decoder (tools), for comparison with the compiled plan above.
  Setup s = make("classic");
  std::size_t i = 0;
  for (auto _ : state) {
    const CanFrame& f = s.frames[i];
    const DbcMessage* m = s.dbc.find_message(f.id, f.extended);
    benchmark::DoNotOptimize(decode_message(*m, f));
    i = (i + 1) & 4095;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

}  // namespace

BENCHMARK(BM_SampleDecoderClassic);
BENCHMARK(BM_SampleDecoderFd);
BENCHMARK(BM_CandumpParseLine);
BENCHMARK(BM_DbcDecodeMessageMap);
BENCHMARK_MAIN();
