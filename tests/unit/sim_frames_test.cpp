// Simulator frames: encoded with the reference module's DBC + mapping, decoded back by the
// transport decoder to the simulated values within the DBC quantisation, counters and CRCs valid.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "ecompass/sim/frame_generator.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"

namespace ecompass::sim {
namespace {

namespace tp = ecompass::transport;

struct Layout {
  tp::DbcDatabase dbc;
  tp::Mapping mapping;
};

Layout load_reference(bool fd) {
  auto dbc = tp::load_dbc(reference_dbc_path(fd));
  auto mapping = tp::load_mapping(reference_mapping_path(fd));
  EXPECT_TRUE(dbc) << dbc.error();
  EXPECT_TRUE(mapping) << mapping.error();
  return {*dbc, *mapping};
}

SensorKind sim_kind(tp::SensorKind k) {
  return k == tp::SensorKind::kAccel  ? SensorKind::kAccel
         : k == tp::SensorKind::kGyro ? SensorKind::kGyro
                                      : SensorKind::kMag;
}

// Half an LSB of each sensor, in SI units, from the DBC factor and the mapping's unit.
std::map<SensorKind, double> half_lsb(const Layout& layout) {
  std::map<SensorKind, double> out;
  for (const auto& m : layout.mapping.messages) {
    const tp::DbcMessage* msg = layout.dbc.find_message(m.message);
    for (const auto& s : m.sensors) {
      const double factor = msg->find_signal(s.axes[0])->factor;
      out[sim_kind(s.kind)] = 0.5 * factor * s.scale_to_si;
    }
  }
  return out;
}

SimParams tumble(double duration, bool fd) {
  SimParams p;
  p.trajectory.scenario = Scenario::kTumble;
  p.trajectory.duration_s = duration;
  p.start_ns = 1'765'000'000'000'000'000;
  p.seed = 7;
  if (fd) p.mag_rate_hz = p.accel_rate_hz;
  return p;
}

void check_round_trip(bool fd) {
  const Layout layout = load_reference(fd);
  const auto lsb = half_lsb(layout);
  const SimParams params = tumble(3.0, fd);
  auto created = FrameGenerator::create(params, layout.dbc, layout.mapping);
  ASSERT_TRUE(created) << created.error();
  auto decoder = tp::SampleDecoder::create(layout.dbc, layout.mapping);
  ASSERT_TRUE(decoder) << decoder.error();

  std::map<SensorKind, int> samples_seen;
  std::int64_t last_stamp = params.start_ns;
  std::size_t frames = 0;
  std::vector<tp::SensorSample> decoded;
  while (auto f = created->next_frame()) {
    ++frames;
    ASSERT_EQ(f->frame.fd, fd);
    ASSERT_GE(f->frame.stamp_ns, last_stamp);
    last_stamp = f->frame.stamp_ns;
    decoded.clear();
    ASSERT_EQ(decoder->decode(f->frame, decoded), tp::FrameVerdict::kDecoded)
        << "frame " << frames << " of " << f->message;
    ASSERT_EQ(decoded.size(), f->samples.size());
    for (const auto& d : decoded) {
      const SensorKind kind = sim_kind(d.kind);
      const SensorSample* sent = nullptr;
      for (const auto& s : f->samples) {
        if (s.kind == kind) sent = &s;
      }
      ASSERT_NE(sent, nullptr);
      EXPECT_EQ(d.stamp_ns, sent->stamp_ns);
      for (int i = 0; i < 3; ++i) {
        ASSERT_NEAR(d.value[i], sent->value[i], lsb.at(kind) * (1 + 1e-9))
            << sensor_name(kind) << " axis " << i << " t=" << sent->t_s;
      }
      ++samples_seen[kind];
    }
  }
  const tp::DecoderCounters c = decoder->counters();
  EXPECT_EQ(c.rejected(), 0u);
  EXPECT_EQ(c.frames_lost, 0u);
  EXPECT_EQ(c.out_of_range, 0u);
  EXPECT_EQ(created->frames_generated(), frames);
  EXPECT_EQ(samples_seen[SensorKind::kAccel], 600);
  EXPECT_EQ(samples_seen[SensorKind::kGyro], 600);
  EXPECT_EQ(samples_seen[SensorKind::kMag], fd ? 600 : 300);
  EXPECT_EQ(frames, fd ? 600u : 1500u);
}

TEST(SimFrames, ClassicFramesDecodeToSimulatedValuesWithinQuantisation) {
  check_round_trip(false);
}

TEST(SimFrames, FdFramesDecodeToSimulatedValuesWithinQuantisation) {
  check_round_trip(true);
}

TEST(SimFrames, QuantisationIsVisibleInDecodedValues) {
  // The decoder does not just echo the simulated value: it differs by up to half an LSB.
  const Layout layout = load_reference(false);
  auto created = FrameGenerator::create(tumble(1.0, false), layout.dbc, layout.mapping);
  ASSERT_TRUE(created) << created.error();
  auto decoder = tp::SampleDecoder::create(layout.dbc, layout.mapping);
  ASSERT_TRUE(decoder);
  double largest = 0.0;
  std::vector<tp::SensorSample> decoded;
  while (auto f = created->next_frame()) {
    decoded.clear();
    decoder->decode(f->frame, decoded);
    for (int i = 0; i < 3; ++i) {
      largest = std::max(largest, std::abs(decoded.at(0).value[i] - f->samples.at(0).value[i]));
    }
  }
  EXPECT_GT(largest, 0.0);
}

TEST(SimFrames, MountingRotationIsUndoneByTheDecoder) {
  // A module mounted rotated: the frames carry sensor-axis values (mounting^T * body), the
  // decoder with the same mapping gives the body-frame values back.
  Layout layout = load_reference(false);
  const Eigen::Matrix3d mounting = tp::rotation_from_rpy_deg(180.0, 0.0, 90.0);
  for (auto& m : layout.mapping.messages) {
    for (auto& s : m.sensors) s.mounting = mounting;
  }
  const auto lsb = half_lsb(layout);
  auto created = FrameGenerator::create(tumble(0.5, false), layout.dbc, layout.mapping);
  ASSERT_TRUE(created) << created.error();
  auto decoder = tp::SampleDecoder::create(layout.dbc, layout.mapping);
  ASSERT_TRUE(decoder) << decoder.error();
  auto identity =
      tp::SampleDecoder::create(load_reference(false).dbc, load_reference(false).mapping);
  ASSERT_TRUE(identity);
  std::vector<tp::SensorSample> decoded, raw;
  double largest_axis_change = 0.0;
  while (auto f = created->next_frame()) {
    decoded.clear();
    raw.clear();
    ASSERT_EQ(decoder->decode(f->frame, decoded), tp::FrameVerdict::kDecoded);
    ASSERT_EQ(identity->decode(f->frame, raw), tp::FrameVerdict::kDecoded);
    const SensorSample& sent = f->samples.at(0);
    for (int i = 0; i < 3; ++i) {
      ASSERT_NEAR(decoded.at(0).value[i], sent.value[i], 2.0 * lsb.at(sent.kind))
          << sensor_name(sent.kind) << " axis " << i << " sent " << sent.value.transpose()
          << " decoded " << decoded.at(0).value.transpose() << " sensor axes "
          << raw.at(0).value.transpose();
    }
    // In sensor axes the values are different (the rotation is not the identity).
    largest_axis_change = std::max(largest_axis_change, (raw.at(0).value - sent.value).norm());
  }
  EXPECT_GT(largest_axis_change, 1.0);
}

TEST(SimFrames, SameSeedSameFramesAndCountersWrap) {
  const Layout layout = load_reference(false);
  auto a = FrameGenerator::create(tumble(1.0, false), layout.dbc, layout.mapping);
  auto b = FrameGenerator::create(tumble(1.0, false), layout.dbc, layout.mapping);
  ASSERT_TRUE(a && b);
  std::size_t n = 0;
  while (auto fa = a->next_frame()) {
    auto fb = b->next_frame();
    ASSERT_TRUE(fb);
    ASSERT_EQ(fa->frame, fb->frame) << n;
    ++n;
  }
  EXPECT_FALSE(b->next_frame());
  EXPECT_EQ(n, 500u);  // 1 s: 100 mag + 200 accel + 200 gyro
}

TEST(SimFrames, FdNeedsEqualRatesAndReferenceFilesLoad) {
  SimParams p = tumble(1.0, true);
  p.mag_rate_hz = 100.0;  // FD frame carries mag with accel and gyro: must share the rate
  auto created = FrameGenerator::create_reference(p, true);
  EXPECT_FALSE(created);
  EXPECT_NE(created.error().find("rates must be equal"), std::string::npos) << created.error();
  auto classic = FrameGenerator::create_reference(tumble(0.5, false), false);
  ASSERT_TRUE(classic) << classic.error();
  EXPECT_EQ(classic->messages().size(), 3u);
  auto missing = FrameGenerator::create_from_files(p, "/nonexistent.dbc", "/nonexistent.yaml");
  EXPECT_FALSE(missing);
  EXPECT_NE(missing.error().find("nonexistent.dbc"), std::string::npos) << missing.error();
}

}  // namespace
}  // namespace ecompass::sim
