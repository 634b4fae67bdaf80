// Mapping YAML, E2E (CRC-8/SAE-J1850, alive counter), SampleDecoder/SampleEncoder, bus events.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>

#include "ecompass/transport/bus_state.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/e2e.hpp"
#include "ecompass/transport/imu_grouping.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"

using namespace ecompass::transport;

namespace {

const std::string kCanDir = std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/";
constexpr double kPi = 3.14159265358979323846;

struct Module {
  DbcDatabase dbc;
  Mapping mapping;
};

Module load_module(const std::string& variant, const std::string& mapping_override = {}) {
  auto d = load_dbc(kCanDir + "ecompass_module_" + variant + ".dbc");
  if (!d) throw std::runtime_error(d.error());
  auto m = mapping_override.empty() ? load_mapping(kCanDir + "ecompass_module_" + variant + ".yaml")
                                    : parse_mapping(mapping_override);
  if (!m) throw std::runtime_error(m.error());
  return {*d, *m};
}

// The module's encoder and decoder (throws if they cannot be made).
struct Codec {
  SampleEncoder enc;
  SampleDecoder dec;
};
Codec codec_of(const Module& mod) {
  auto enc = SampleEncoder::create(mod.dbc, mod.mapping);
  auto dec = SampleDecoder::create(mod.dbc, mod.mapping);
  if (!enc || !dec) throw std::runtime_error(enc ? dec.error() : enc.error());
  return {std::move(*enc), std::move(*dec)};
}

BodyValues typical() {
  BodyValues v;
  v.mag = Eigen::Vector3d(18.25, -2.5, 44.1);
  v.accel = Eigen::Vector3d(0.3, -0.2, -9.78);
  v.gyro = Eigen::Vector3d(0.05, -0.01, 0.2);
  return v;
}

}  // namespace

TEST(E2e, Crc8SaeJ1850CheckValues) {
  const std::string check = "123456789";
  // Catalogue check value of CRC-8/SAE-J1850.
  EXPECT_EQ(crc8_sae_j1850(reinterpret_cast<const std::uint8_t*>(check.data()), check.size()),
            0x4B);
  // AUTOSAR SWS CRC Library examples for Crc_CalculateCRC8.
  const std::uint8_t zeros[4] = {0, 0, 0, 0};
  EXPECT_EQ(crc8_sae_j1850(zeros, 4), 0x59);
  const std::uint8_t v2[3] = {0xF2, 0x01, 0x83};
  EXPECT_EQ(crc8_sae_j1850(v2, 3), 0x37);
  const std::uint8_t ff[4] = {0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(crc8_sae_j1850(ff, 4), 0x74);
  // The E2E form skips the CRC byte and prefixes the data id.
  std::uint8_t payload[4] = {0xF2, 0x01, 0x83, 0xAA};
  std::uint8_t with_id[5] = {0x34, 0x12, 0xF2, 0x01, 0x83};
  EXPECT_EQ(compute_e2e_crc(0x1234, payload, 4, 3), crc8_sae_j1850(with_id, 5));
}

TEST(E2e, AliveCounterVerdicts) {
  AliveCounterChecker c(AliveCounterParams{16, 3, 0});
  EXPECT_EQ(c.check(5, 0).verdict, CounterVerdict::kInitial);
  EXPECT_EQ(c.check(6, 0).verdict, CounterVerdict::kOk);
  EXPECT_EQ(c.check(6, 0).verdict, CounterVerdict::kRepeated);
  auto lost = c.check(9, 0);
  EXPECT_EQ(lost.verdict, CounterVerdict::kFramesLost);
  EXPECT_EQ(lost.lost, 2u);
  EXPECT_EQ(c.check(15, 0).verdict, CounterVerdict::kFramesLost);  // +6
  EXPECT_EQ(c.check(0, 0).verdict, CounterVerdict::kOk);           // wraps
  EXPECT_EQ(c.check(14, 0).verdict, CounterVerdict::kStale);       // behind by 2
  EXPECT_EQ(c.check(13, 0).verdict, CounterVerdict::kStale);
  EXPECT_EQ(c.check(12, 0).verdict, CounterVerdict::kStale);
  // Three rejects in a row: the next frame resynchronises (a restarted sender).
  EXPECT_EQ(c.check(11, 0).verdict, CounterVerdict::kInitial);
  EXPECT_EQ(c.check(12, 0).verdict, CounterVerdict::kOk);
}

TEST(E2e, AliveCounterResyncsAfterAGap) {
  AliveCounterChecker c(AliveCounterParams{16, 0, 1'000'000});
  EXPECT_EQ(c.check(3, 0).verdict, CounterVerdict::kInitial);
  EXPECT_EQ(c.check(3, 500'000).verdict, CounterVerdict::kRepeated);
  EXPECT_EQ(c.check(3, 2'000'000).verdict, CounterVerdict::kInitial);
}

TEST(Mapping, ReferenceMappingsLoad) {
  for (const char* v : {"classic", "fd"}) {
    auto m = load_mapping(kCanDir + "ecompass_module_" + std::string(v) + ".yaml");
    ASSERT_TRUE(m) << m.error();
    EXPECT_EQ(m->sensor_id, 1u);
  }
  auto m = load_mapping(kCanDir + "ecompass_module_classic.yaml");
  ASSERT_EQ(m->messages.size(), 3u);
  const auto& acc = m->messages[1];
  EXPECT_EQ(acc.message, "ECOMPASS_ACCEL");
  EXPECT_EQ(acc.counter->signal, "ACC_COUNTER");
  EXPECT_EQ(*acc.crc->data_id, 0x0111);
  EXPECT_EQ(acc.sensors[0].kind, SensorKind::kAccel);
  EXPECT_DOUBLE_EQ(acc.sensors[0].scale_to_si, 9.80665);
}

TEST(Mapping, UnitConversions) {
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kMag, "mG"), 0.1);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kMag, "G"), 100.0);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kMag, "nT"), 1e-3);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kAccel, "mg"), 9.80665e-3);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kAccel, "m/s^2"), 1.0);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kGyro, "deg/s"), kPi / 180);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kGyro, "mdps"), kPi / 180 * 1e-3);
  EXPECT_FALSE(unit_scale_to_si(SensorKind::kGyro, "uT"));
  EXPECT_FALSE(unit_scale_to_si(SensorKind::kMag, "furlong"));
  // Micro, squared and degree as Windows-1252 bytes (CANdb++), micro as the Greek mu, blanks.
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kMag, "\xB5T"), 1.0);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kMag, "\xCE\xBCT"), 1.0);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kMag, " uT\t"), 1.0);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kAccel, "m/s\xB2"), 1.0);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kGyro, "\xB0/s"), kPi / 180);
  EXPECT_DOUBLE_EQ(*unit_scale_to_si(SensorKind::kGyro, "\xC2\xB0/s"), kPi / 180);
  EXPECT_FALSE(unit_scale_to_si(SensorKind::kMag, "u T"));
}

TEST(Mapping, ErrorsNameThePlace) {
  auto r = parse_mapping(
      "messages:\n  - message: M\n    sensors:\n      - {kind: accel, unit: furlong, axes: [A, B, "
      "C]}\n",
      "m.yaml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("m.yaml: messages[0].sensors[0].unit: unknown unit 'furlong'"),
            std::string::npos)
      << r.error();
  r = parse_mapping(
      "messages:\n  - message: M\n    sensors:\n      - {kind: compass, unit: uT, axes: [A, B, "
      "C]}\n");
  EXPECT_NE(r.error().find("unknown kind 'compass'"), std::string::npos) << r.error();
  r = parse_mapping(
      "mounting: {matrix: [[1,0,0],[0,1,0],[0,0,2]]}\nmessages:\n  - message: M\n    sensors:\n    "
      "  - {kind: mag, unit: uT, axes: [A, B, C]}\n");
  EXPECT_NE(r.error().find("not a rotation"), std::string::npos) << r.error();
  r = parse_mapping(
      "messages:\n  - message: M\n    sensors:\n      - {kind: mag, unit: uT, axes: [A, B]}\n");
  EXPECT_NE(r.error().find("axes"), std::string::npos) << r.error();
  r = parse_mapping("messages: [\n");
  EXPECT_NE(r.error().find("YAML"), std::string::npos) << r.error();
  // Against a DBC: unknown signal or message.
  Module mod = load_module("classic");
  auto bad = parse_mapping(
      "messages:\n  - message: ECOMPASS_MAG\n    sensors:\n      - {kind: mag, unit: uT, axes: "
      "[MAG_X, MAG_Y, MAG_W]}\n");
  ASSERT_TRUE(bad) << bad.error();
  auto d = SampleDecoder::create(mod.dbc, *bad);
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().find("'MAG_W' not in DBC message ECOMPASS_MAG"), std::string::npos)
      << d.error();
  auto bad_crc = parse_mapping(
      "messages:\n  - message: ECOMPASS_MAG\n    crc: {signal: MAG_X}\n    sensors:\n      - "
      "{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}\n");
  ASSERT_TRUE(bad_crc);
  EXPECT_NE(SampleDecoder::create(mod.dbc, *bad_crc).error().find("must be 8 bits"),
            std::string::npos);
}

TEST(SampleDecoder, AMappingUnitThatContradictsTheDbcIsRefused) {
  // The reference DBC gives MAG_X..Z in "uT": a mapping saying gauss would decode every field
  // 100 times too strong, with nothing else to show it.
  Module mod = load_module("classic");
  auto gauss = parse_mapping(
      "messages:\n  - message: ECOMPASS_MAG\n    sensors:\n      - {kind: mag, unit: gauss, axes: "
      "[MAG_X, MAG_Y, MAG_Z]}\n");
  ASSERT_TRUE(gauss) << gauss.error();
  const auto d = SampleDecoder::create(mod.dbc, *gauss);
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().find("'MAG_X' is in 'uT' in the DBC but the mapping says unit 'gauss'"),
            std::string::npos)
      << d.error();
  // The same unit spelled as the DBC spells it is fine.
  auto ut = parse_mapping(
      "messages:\n  - message: ECOMPASS_MAG\n    sensors:\n      - {kind: mag, unit: uT, axes: "
      "[MAG_X, MAG_Y, MAG_Z]}\n");
  ASSERT_TRUE(ut) << ut.error();
  EXPECT_TRUE(SampleDecoder::create(mod.dbc, *ut));
}

// What `reader --imu-topic combined` publishes per frame: the FD frame's accelerometer and
// gyroscope as one group, a classic frame's one sensor alone, magnetometers never.
TEST(ImuGrouping, AnFdFramesPairIsOneGroupAndAClassicFrameGivesOnePart) {
  for (const char* variant : {"classic", "fd"}) {
    Module mod = load_module(variant);
    auto enc = SampleEncoder::create(mod.dbc, mod.mapping);
    auto dec = SampleDecoder::create(mod.dbc, mod.mapping);
    ASSERT_TRUE(enc && dec) << variant;
    std::size_t groups_seen = 0, pairs = 0;
    for (const auto& name : enc->message_names()) {
      std::vector<SensorSample> samples;
      ASSERT_EQ(dec->decode(enc->encode(name, typical(), 1'000'000'000), samples),
                FrameVerdict::kDecoded);
      std::vector<ImuGroup> groups;
      group_imu_samples(samples, groups);
      for (const auto& g : groups) {
        ++groups_seen;
        pairs += g.accel != nullptr && g.gyro != nullptr;
        EXPECT_EQ(g.stamp_ns, 1'000'000'000);
        if (g.accel != nullptr) {
          EXPECT_EQ(g.accel->kind, SensorKind::kAccel);
        }
        if (g.gyro != nullptr) {
          EXPECT_EQ(g.gyro->kind, SensorKind::kGyro);
        }
      }
    }
    if (std::string(variant) == "fd") {
      EXPECT_EQ(groups_seen, 1u);  // one frame: mag (not grouped) + the pair
      EXPECT_EQ(pairs, 1u);
    } else {
      EXPECT_EQ(groups_seen, 2u);  // the accel frame and the gyro frame, one part each
      EXPECT_EQ(pairs, 0u);
    }
  }
}

TEST(ImuGrouping, PartsPairOnlyWithinOneModuleAndStampAndNoneIsLostOrMergedTwice) {
  auto sample = [](SensorKind kind, std::uint32_t sensor, std::int64_t t) {
    SensorSample s;
    s.kind = kind;
    s.sensor_id = sensor;
    s.stamp_ns = t;
    return s;
  };
  const std::vector<SensorSample> samples = {
      sample(SensorKind::kAccel, 1, 10), sample(SensorKind::kGyro, 2, 10),   // two modules
      sample(SensorKind::kGyro, 1, 10),  sample(SensorKind::kAccel, 1, 10),  // a second accel
      sample(SensorKind::kGyro, 1, 20),  sample(SensorKind::kMag, 1, 10)};
  std::vector<ImuGroup> groups = {ImuGroup{}};  // replaced, not appended to
  group_imu_samples(samples, groups);
  ASSERT_EQ(groups.size(), 4u);
  EXPECT_EQ(groups[0].accel, &samples[0]);  // module 1 at 10: its accel and gyro
  EXPECT_EQ(groups[0].gyro, &samples[2]);
  EXPECT_EQ(groups[1].sensor_id, 2u);  // module 2's gyro alone
  EXPECT_EQ(groups[1].accel, nullptr);
  EXPECT_EQ(groups[1].gyro, &samples[1]);
  EXPECT_EQ(groups[2].accel, &samples[3]);  // the second accel of module 1 at 10: its own group
  EXPECT_EQ(groups[2].gyro, nullptr);
  EXPECT_EQ(groups[3].stamp_ns, 20);  // another stamp, another group
  EXPECT_EQ(groups[3].gyro, &samples[4]);
  group_imu_samples({}, groups);
  EXPECT_TRUE(groups.empty());
}

TEST(SampleDecoder, EncodeDecodeRoundTripBothVariants) {
  for (const char* variant : {"classic", "fd"}) {
    auto [enc, dec] = codec_of(load_module(variant));
    const BodyValues v = typical();
    std::vector<SensorSample> out;
    std::int64_t t = 1'700'000'000'000'000'000;
    for (int i = 0; i < 40; ++i) {
      for (const auto& name : enc.message_names()) {
        const CanFrame f = enc.encode(name, v, t);
        EXPECT_EQ(dec.decode(f, out), FrameVerdict::kDecoded) << variant << " " << name << " " << i;
      }
      t += 5'000'000;
    }
    ASSERT_EQ(out.size(), 120u) << variant;
    for (const auto& s : out) {
      const Eigen::Vector3d& want = s.kind == SensorKind::kMag     ? *v.mag
                                    : s.kind == SensorKind::kAccel ? *v.accel
                                                                   : *v.gyro;
      // Quantisation: half an LSB (0.025 uT, 0.0024 m/s^2, 0.00055 rad/s).
      const double lsb = s.kind == SensorKind::kMag     ? 0.05
                         : s.kind == SensorKind::kAccel ? 9.80665 / 2048
                                                        : kPi / 180 / 16;
      EXPECT_LE((s.value - want).cwiseAbs().maxCoeff(), 0.5 * lsb + 1e-12)
          << variant << " " << to_string(s.kind);
      EXPECT_EQ(s.sensor_id, 1u);
      EXPECT_EQ(s.flags & ~static_cast<std::uint32_t>(kSampleResynced), 0u);
    }
    const auto c = dec.counters();
    EXPECT_EQ(c.rejected(), 0u);
    EXPECT_EQ(c.samples, 120u);
    EXPECT_EQ(c.counter_resyncs, 0u);  // the first frame of each message is not a resync
    EXPECT_EQ(c.frames_lost, 0u);
  }
}

// A sensor's own saturation report, through the reference mappings' `saturated:`: the classic
// *_STATUS code 1, a bit of the FD frame's IMU_STATUS (shared by three sensors, so one sensor's
// bit leaves the others unflagged). It used to be decoded as nothing: SAMPLE_FLAG_SATURATED was
// never set, and a clipped field was fitted by the calibrator.
TEST(SampleDecoder, ASensorsSaturationReportFlagsItsSamplesOnly) {
  for (const char* variant : {"classic", "fd"}) {
    auto [enc, dec] = codec_of(load_module(variant));
    BodyValues v = typical();
    v.saturated[static_cast<std::size_t>(SensorKind::kAccel)] = true;
    std::vector<SensorSample> out;
    for (const auto& name : enc.message_names())
      EXPECT_EQ(dec.decode(enc.encode(name, v, 1'700'000'000'000'000'000), out),
                FrameVerdict::kDecoded);
    ASSERT_EQ(out.size(), 3u) << variant;
    for (const auto& smp : out)
      EXPECT_EQ((smp.flags & kSampleSaturated) != 0, smp.kind == SensorKind::kAccel)
          << variant << " " << to_string(smp.kind);
    EXPECT_EQ(dec.counters().saturated, 1u) << variant;
  }
  // The status signal is checked as the other roles are.
  Module mod = load_module("classic");
  const auto refused = [&](const std::string& saturated) {
    auto m = parse_mapping(
        "messages:\n  - message: ECOMPASS_MAG\n    counter: {signal: MAG_COUNTER}\n    sensors:\n"
        "      - {kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z], saturated: " +
        saturated + "}\n");
    if (!m) return m.error();
    auto d = SampleDecoder::create(mod.dbc, *m);
    return d ? std::string() : d.error();
  };
  EXPECT_EQ(refused("{signal: MAG_STATUS, equals: 1}"), "");
  EXPECT_NE(refused("{signal: MAG_COUNTER, equals: 1}").find("'MAG_COUNTER' has two roles"),
            std::string::npos);
  EXPECT_NE(refused("{signal: MAG_X, equals: 1}").find("must be an unsigned integer"),
            std::string::npos);
  EXPECT_NE(refused("{signal: MAG_NOPE, mask: 1}").find("'MAG_NOPE' not in DBC message"),
            std::string::npos);
  EXPECT_NE(refused("{signal: MAG_STATUS, equals: 1, mask: 1}").find("must be {signal: NAME"),
            std::string::npos);
  EXPECT_NE(refused("{signal: MAG_STATUS, mask: 0}").find("must have a bit set"),
            std::string::npos);
}

// The encoder (the simulator's) counts every value it cannot send as it is: past the DBC range
// (sent as it is, for the decoder to flag out_of_range) or past what the raw field holds (sent
// at the field's limit). An unsigned field with a range of [-1300|1300] sent -25 uT as 0
// uncounted.
TEST(SampleEncoder, AValuePastTheRangeOrTheFieldIsCounted) {
  Module mod = load_module("classic");
  DbcSignal* x = nullptr;
  DbcSignal* y = nullptr;
  for (auto& m : mod.dbc.messages)
    for (auto& sig : m.signals) {
      if (sig.name == "MAG_X") x = &sig;
      if (sig.name == "MAG_Y") y = &sig;
    }
  ASSERT_TRUE(x && y);
  x->minimum = -1.0;  // a range narrower than the field
  x->maximum = 1.0;
  y->is_signed = false;  // a field that cannot hold the range's negative half
  auto enc = SampleEncoder::create(mod.dbc, mod.mapping);
  auto dec = SampleDecoder::create(mod.dbc, mod.mapping);
  ASSERT_TRUE(enc && dec);
  BodyValues v;
  v.mag = Eigen::Vector3d(18.25, -25.0, 44.1);
  std::vector<SensorSample> out;
  ASSERT_EQ(dec->decode(enc->encode("ECOMPASS_MAG", v, 1'700'000'000'000'000'000), out),
            FrameVerdict::kDecoded);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].value.x(), 18.25, 0.03);  // past the range, flagged by the decoder
  EXPECT_TRUE(out[0].flags & kSampleOutOfRange);
  EXPECT_NEAR(out[0].value.y(), 0.0, 1e-9);   // at the field's limit
  EXPECT_NEAR(out[0].value.z(), 44.1, 0.03);  // unchanged
  EXPECT_EQ(enc->values_out_of_range(), 2u);
}

// The simulator's sensor saturates as a real one does: a value beyond its range is sent at the
// limit with the sensor's saturation status set, so the calibrator and the fusion never take a
// clipped field or acceleration for a reading (it was sent clipped and unflagged).
TEST(SampleEncoder, AValueBeyondTheRangeSetsTheSensorsSaturationStatus) {
  for (const char* variant : {"classic", "fd"}) {
    auto [enc, dec] = codec_of(load_module(variant));
    BodyValues v = typical();
    v.accel = Eigen::Vector3d(0.0, 0.0, -30.0 * 9.80665);  // 30 g: beyond the 16 g range
    std::vector<SensorSample> out;
    for (const auto& name : enc.message_names())
      EXPECT_EQ(dec.decode(enc.encode(name, v, 1'700'000'000'000'000'000), out),
                FrameVerdict::kDecoded);
    ASSERT_EQ(out.size(), 3u) << variant;
    for (const auto& smp : out) {
      EXPECT_EQ((smp.flags & kSampleSaturated) != 0, smp.kind == SensorKind::kAccel)
          << variant << " " << to_string(smp.kind);
      if (smp.kind == SensorKind::kAccel) {
        EXPECT_LT(smp.value.z(), -15.0 * 9.80665) << variant;  // at the end of the range
      }
    }
    EXPECT_EQ(enc.values_out_of_range(), 1u) << variant;
  }
}

TEST(SampleDecoder, MountingRotationAppliesSensorToBody) {
  // Sensor mounted upside down about x (roll 180 deg): sensor y = -body y, sensor z = -body z.
  const std::string yaml =
      "sensor_id: 7\nmounting: {rpy_deg: [180, 0, 0]}\nmessages:\n"
      "  - message: ECOMPASS_MAG\n    counter: MAG_COUNTER\n    crc: {signal: MAG_CRC, data_id: "
      "0x0110}\n"
      "    sensors:\n      - {kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}\n";
  Module rotated = load_module("classic", yaml);
  Module plain = load_module("classic");
  auto plain_enc = SampleEncoder::create(plain.dbc, plain.mapping);
  auto dec = SampleDecoder::create(rotated.dbc, rotated.mapping);
  ASSERT_TRUE(dec) << dec.error();
  BodyValues v;
  v.mag = Eigen::Vector3d(10, 20, 30);  // what the sensor measures on its own axes
  std::vector<SensorSample> out;
  ASSERT_EQ(dec->decode(plain_enc->encode("ECOMPASS_MAG", v, 1), out), FrameVerdict::kDecoded);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].value.x(), 10, 1e-9);
  EXPECT_NEAR(out[0].value.y(), -20, 1e-9);
  EXPECT_NEAR(out[0].value.z(), -30, 1e-9);
  EXPECT_EQ(out[0].sensor_id, 7u);
}

TEST(SampleDecoder, BadInputIsCountedNeverFatal) {
  Module mod = load_module("classic");
  auto enc = SampleEncoder::create(mod.dbc, mod.mapping);
  auto dec = SampleDecoder::create(mod.dbc, mod.mapping);
  ASSERT_TRUE(enc && dec);
  SampleDecoder& d = *dec;
  std::vector<SensorSample> out;
  const BodyValues v = typical();
  std::int64_t t = 1'000'000'000;
  auto next = [&](const char* msg) {
    t += 10'000'000;
    return enc->encode(msg, v, t);
  };
  EXPECT_EQ(d.decode(next("ECOMPASS_MAG"), out), FrameVerdict::kDecoded);

  CanFrame unknown = next("ECOMPASS_MAG");
  unknown.id = 0x555;
  EXPECT_EQ(d.decode(unknown, out), FrameVerdict::kUnknownId);
  CanFrame ext = next("ECOMPASS_MAG");
  ext.extended = true;  // same number as a 29-bit id: a different frame
  EXPECT_EQ(d.decode(ext, out), FrameVerdict::kUnknownId);

  CanFrame shortf = next("ECOMPASS_MAG");
  shortf.len = 6;
  EXPECT_EQ(d.decode(shortf, out), FrameVerdict::kDlcTooShort);

  CanFrame corrupt = next("ECOMPASS_MAG");
  corrupt.data[2] ^= 0x10;
  EXPECT_EQ(d.decode(corrupt, out), FrameVerdict::kCrcError);

  // The rejected and foreign frames above consumed counter values 1..4 of the encoder; restart
  // at 1 so that the next frame follows the last accepted one (counter 0) directly.
  enc->set_next_counter("ECOMPASS_MAG", 1);
  const CanFrame good = next("ECOMPASS_MAG");
  EXPECT_EQ(d.decode(good, out), FrameVerdict::kDecoded);
  EXPECT_EQ(d.decode(good, out), FrameVerdict::kCounterRepeated);  // replayed frame

  // Counter jump: two frames never arrive.
  next("ECOMPASS_MAG");
  next("ECOMPASS_MAG");
  const std::size_t before = out.size();
  EXPECT_EQ(d.decode(next("ECOMPASS_MAG"), out), FrameVerdict::kDecoded);
  EXPECT_TRUE(out[before].flags & kSampleFramesLost);

  // A frame copied onto another id fails the CRC (data id differs).
  CanFrame moved = next("ECOMPASS_ACCEL");
  moved.id = 0x112;
  EXPECT_EQ(d.decode(moved, out), FrameVerdict::kCrcError);

  // Out of range: decoded but flagged. +1300 uT is the DBC max; the raw range goes to 1638 uT.
  BodyValues big;
  big.mag = Eigen::Vector3d(1500, 0, 0);
  t += 10'000'000;
  const std::size_t at = out.size();
  EXPECT_EQ(d.decode(enc->encode("ECOMPASS_MAG", big, t), out), FrameVerdict::kDecoded);
  EXPECT_TRUE(out[at].flags & kSampleOutOfRange);
  EXPECT_NEAR(out[at].value.x(), 1500, 0.05);

  CanFrame remote = good;
  remote.remote = true;
  EXPECT_EQ(d.decode(remote, out), FrameVerdict::kNonData);

  const DecoderCounters c = d.counters();
  EXPECT_EQ(c.unknown_id, 2u);
  EXPECT_EQ(c.dlc_too_short, 1u);
  EXPECT_EQ(c.crc_errors, 2u);
  EXPECT_EQ(c.counter_repeated, 1u);
  EXPECT_EQ(c.frames_lost, 2u);
  EXPECT_EQ(c.out_of_range, 1u);
  EXPECT_EQ(c.non_data, 1u);
  EXPECT_EQ(c.frames_decoded, 4u);
  EXPECT_EQ(c.rejected(), 4u);
  d.reset();
  EXPECT_EQ(d.counters().frames, 0u);
}

TEST(SampleDecoder, StaleCounterRejected) {
  Module mod = load_module("classic");
  auto enc = SampleEncoder::create(mod.dbc, mod.mapping);
  auto dec = SampleDecoder::create(mod.dbc, mod.mapping);
  std::vector<SensorSample> out;
  const BodyValues v = typical();
  enc->set_next_counter("ECOMPASS_GYRO", 10);
  EXPECT_EQ(dec->decode(enc->encode("ECOMPASS_GYRO", v, 1'000'000), out), FrameVerdict::kDecoded);
  enc->set_next_counter("ECOMPASS_GYRO", 8);
  EXPECT_EQ(dec->decode(enc->encode("ECOMPASS_GYRO", v, 2'000'000), out),
            FrameVerdict::kCounterStale);
  EXPECT_EQ(dec->counters().counter_stale, 1u);
}

TEST(BusState, ErrorFramesToEvents) {
  CanFrame f;
  f.error = true;
  f.id = 0x004 | 0x200;  // CAN_ERR_CRTL | CAN_ERR_CNT
  f.len = 8;
  f.data = {};
  f.data[1] = 0x20;  // CAN_ERR_CRTL_TX_PASSIVE
  f.data[6] = 140;
  f.data[7] = 3;
  auto ev = decode_error_frame(f);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, BusEventKind::kErrorPassive);
  EXPECT_EQ(ev[0].tx_errors, 140);
  BusStateTracker t;
  EXPECT_TRUE(t.apply(ev[0]));
  EXPECT_EQ(t.state(), BusState::kErrorPassive);
  f.id = 0x040;  // CAN_ERR_BUSOFF
  ev = decode_error_frame(f);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, BusEventKind::kBusOff);
  t.apply(ev[0]);
  EXPECT_EQ(t.state(), BusState::kBusOff);
  // While bus-off a warning does not change the state; a restart does.
  f.id = 0x004;
  f.data[1] = 0x08;  // TX_WARNING
  t.apply(decode_error_frame(f).at(0));
  EXPECT_EQ(t.state(), BusState::kBusOff);
  f.id = 0x100;  // CAN_ERR_RESTARTED
  t.apply(decode_error_frame(f).at(0));
  EXPECT_EQ(t.state(), BusState::kErrorActive);
  f.id = 0x008 | 0x020;  // PROT | ACK
  ev = decode_error_frame(f);
  ASSERT_EQ(ev.size(), 2u);
  CanFrame data;
  EXPECT_TRUE(decode_error_frame(data).empty());
}

TEST(SampleDecoder, RandomFramesNeverCrashAndCountersAddUp) {
  // Garbage on the bus (random ids near the mapped ones, random lengths and bytes, some FD,
  // remote and error frames): every frame gets exactly one verdict and the counters add up.
  Module mod = load_module("classic");
  auto dec = SampleDecoder::create(mod.dbc, mod.mapping);
  ASSERT_TRUE(dec);
  std::mt19937_64 rng(2024);
  std::vector<SensorSample> out;
  std::map<FrameVerdict, std::uint64_t> verdicts;
  constexpr int kFrames = 100000;
  for (int i = 0; i < kFrames; ++i) {
    CanFrame f;
    f.id = 0x10E + static_cast<std::uint32_t>(rng() % 8);
    f.extended = rng() % 10 == 0;
    f.fd = rng() % 10 == 0;
    f.remote = rng() % 50 == 0;
    f.error = rng() % 50 == 0;
    f.len = static_cast<std::uint8_t>(f.fd ? 64 : rng() % 9);
    for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
    f.stamp_ns = static_cast<std::int64_t>(i) * 1'000'000;
    out.clear();
    const FrameVerdict v = dec->decode(f, out);
    ++verdicts[v];
    EXPECT_EQ(out.empty(), v != FrameVerdict::kDecoded);
    for (const auto& s : out) EXPECT_TRUE(s.value.allFinite());
  }
  const DecoderCounters c = dec->counters();
  EXPECT_EQ(c.frames, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(c.frames_decoded + c.unknown_id + c.non_data + c.rejected(), c.frames);
  EXPECT_EQ(c.frames_decoded, verdicts[FrameVerdict::kDecoded]);
  EXPECT_EQ(c.crc_errors, verdicts[FrameVerdict::kCrcError]);
  EXPECT_GT(c.crc_errors, 0u);
  EXPECT_GT(c.dlc_too_short, 0u);
  EXPECT_GT(c.unknown_id, 0u);
  // A random byte passes CRC-8 about once in 256 tries.
  EXPECT_LT(c.frames_decoded, c.crc_errors / 50 + 50);
}

// ---- mapping validation (issue 14) --------------------------------------------------------------

namespace {
std::string one_sensor(const std::string& sensor_line, const std::string& message_extra = "") {
  return "messages:\n  - message: ECOMPASS_MAG\n" + message_extra + "    sensors:\n      - " +
         sensor_line + "\n";
}
}  // namespace

TEST(MappingValidation, DuplicateAxesAreRefused) {
  auto r =
      parse_mapping(one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_X, MAG_X]}"), "m.yaml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("m.yaml: messages[0].sensors[0].axes: signal MAG_X is used twice"),
            std::string::npos)
      << r.error();
  // A counter that is also an axis: refused against the DBC.
  auto c = parse_mapping(one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_COUNTER]}",
                                    "    counter: MAG_COUNTER\n"));
  ASSERT_TRUE(c) << c.error();
  Module mod = load_module("classic");
  EXPECT_NE(SampleDecoder::create(mod.dbc, *c).error().find("'MAG_COUNTER' has two roles"),
            std::string::npos);
}

TEST(MappingValidation, UnknownKeysAreErrorsNamingTheKey) {
  struct Case {
    std::string yaml;
    std::string words;
  };
  const std::vector<Case> cases = {
      {one_sensor("{kind: mag, unit: uT, scale: 2, axes: [MAG_X, MAG_Y, MAG_Z]}"),
       "messages[0].sensors[0].scale: unknown key (known here: kind, unit, axes, sensor_id, "
       "mounting, saturated)"},
      {"sensorid: 3\n" + one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}"),
       "sensorid: unknown key"},
      {one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}",
                  "    counter: {signal: C, resync_gap: 1}\n"),
       "messages[0].counter.resync_gap: unknown key"},
      {one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}",
                  "    crc: {signal: C, dataid: 1}\n"),
       "messages[0].crc.dataid: unknown key"},
      {one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z], mounting: {rpy: [0, 0, 0]}}"),
       "mounting.rpy: unknown key"},
      {"messages:\n  - message: ECOMPASS_MAG\n    sensor:\n      - {kind: mag}\n",
       "messages[0].sensor: unknown key"},
  };
  for (const auto& c : cases) {
    auto r = parse_mapping(c.yaml, "m.yaml");
    ASSERT_FALSE(r) << c.yaml;
    EXPECT_NE(r.error().find(c.words), std::string::npos) << r.error();
  }
}

TEST(MappingValidation, NumbersMustBeFiniteAndInRange) {
  const std::string s = "{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}";
  for (const char* gap : {".nan", ".inf", "-1", "1e300"}) {
    auto r = parse_mapping(one_sensor(
        s, std::string("    counter: {signal: MAG_COUNTER, resync_gap_s: ") + gap + "}\n"));
    ASSERT_FALSE(r) << gap;
    EXPECT_NE(r.error().find("resync_gap_s"), std::string::npos) << r.error();
  }
  auto neg = parse_mapping("sensor_id: -1\n" + one_sensor(s));
  ASSERT_FALSE(neg);
  EXPECT_NE(neg.error().find("sensor_id: must not be negative"), std::string::npos) << neg.error();
  auto big = parse_mapping("sensor_id: 4294967297\n" + one_sensor(s));
  EXPECT_FALSE(big);
  auto rpy = parse_mapping("mounting: {rpy_deg: [.nan, 0, 0]}\n" + one_sensor(s));
  ASSERT_FALSE(rpy);
  EXPECT_NE(rpy.error().find("finite"), std::string::npos) << rpy.error();
  // An angle beyond a turn is refused (1e300 deg would give an arbitrary rotation); 360 is not.
  auto huge = parse_mapping("mounting: {rpy_deg: [0, 0, 1e300]}\n" + one_sensor(s));
  ASSERT_FALSE(huge);
  EXPECT_NE(huge.error().find("mounting.rpy_deg: angles must be within +-360 deg"),
            std::string::npos)
      << huge.error();
  auto turn = parse_mapping("mounting: {rpy_deg: [-360, 180, 360]}\n" + one_sensor(s));
  EXPECT_TRUE(turn) << turn.error();
}

TEST(MappingValidation, AKeyGivenTwiceIsRefusedNamingIt) {
  // yaml-cpp keeps both and reads the first: the second would be ignored without a word.
  auto twice = parse_mapping("sensor_id: 1\nsensor_id: 2\n" +
                             one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}"));
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.error().find("sensor_id: given twice (line 2)"), std::string::npos)
      << twice.error();
  auto inner =
      parse_mapping(one_sensor("{kind: mag, unit: uT, unit: gauss, axes: [MAG_X, MAG_Y, MAG_Z]}"));
  ASSERT_FALSE(inner);
  EXPECT_NE(inner.error().find("messages[0].sensors[0].unit: given twice"), std::string::npos)
      << inner.error();
}

TEST(MappingValidation, ADeeplyNestedDocumentGetsAClearMessage) {
  std::string deep = "messages: ";
  for (int i = 0; i < 10000; ++i) deep += "[";
  auto r = parse_mapping(deep, "deep.yaml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("deep.yaml: (document): nested deeper than 32 levels at line 1"),
            std::string::npos)
      << r.error();
  std::string block = "a:\n";
  for (int i = 1; i < 40; ++i) block += std::string(static_cast<std::size_t>(2 * i), ' ') + "a:\n";
  r = parse_mapping(block, "block.yaml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("nested deeper than 32 levels at line 33"), std::string::npos)
      << r.error();
}

// ---- non-finite values -------------------------------------------------------------------------

namespace {
// A module whose magnetometer axes are IEEE float signals, and a frame of it.
const char* kFloatDbc =
    "BO_ 100 FMAG: 12 A\n"
    " SG_ FX : 0|32@1- (1,0) [0|0] \"uT\" A\n"
    " SG_ FY : 32|32@1- (1,0) [0|0] \"uT\" A\n"
    " SG_ FZ : 64|32@1- (1,0) [0|0] \"uT\" A\n"
    "SIG_VALTYPE_ 100 FX : 1;\nSIG_VALTYPE_ 100 FY : 1;\nSIG_VALTYPE_ 100 FZ : 1;\n";
const char* kFloatMapping =
    "mounting: {rpy_deg: [0, 0, 90]}\n"
    "messages:\n  - message: FMAG\n    sensors:\n      - {kind: mag, unit: uT, axes: [FX, FY, "
    "FZ]}\n";
}  // namespace

TEST(SampleDecoder, ANonFiniteAxisRefusesTheWholeSampleAndIsCounted) {
  auto dbc = parse_dbc(kFloatDbc, "f.dbc", DbcParseOptions{true});
  ASSERT_TRUE(dbc) << dbc.error();
  auto map = parse_mapping(kFloatMapping);
  ASSERT_TRUE(map) << map.error();
  auto dec = SampleDecoder::create(*dbc, *map);
  ASSERT_TRUE(dec) << dec.error();
  const DbcMessage& m = *dbc->find_message("FMAG");
  std::vector<SensorSample> out;
  const double inf = std::numeric_limits<double>::infinity();
  std::int64_t t = 1'000;
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), inf, -inf}) {
    CanFrame f = encode_message(m, {{"FX", 1.0}, {"FY", bad}, {"FZ", 3.0}});
    f.stamp_ns = ++t;
    EXPECT_EQ(dec->decode(f, out), FrameVerdict::kNonFinite);
  }
  EXPECT_TRUE(out.empty());  // not a sample with blanks or NaN in the other axes
  CanFrame ok = encode_message(m, {{"FX", 1.0}, {"FY", 2.0}, {"FZ", 3.0}});
  ok.stamp_ns = ++t;
  ASSERT_EQ(dec->decode(ok, out), FrameVerdict::kDecoded);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].value.allFinite());
  EXPECT_EQ(out[0].sequence, 3u);  // the refused samples leave a gap in the sequence
  const DecoderCounters c = dec->counters();
  EXPECT_EQ(c.non_finite, 3u);
  EXPECT_EQ(c.frames_non_finite, 3u);
  EXPECT_EQ(c.samples, 1u);
}

// ---- DBC statements skipped by a tolerant load
// ---------------------------------------------------

TEST(SampleDecoder, AMappingThatUsesASkippedDbcStatementIsRefusedWithItsLine) {
  const std::string text =
      "BO_ 272 ECOMPASS_MAG: 8 A\n"
      " SG_ MAG_X : 0|16@1- (0.05,0) [-1300|1300] \"uT\" A\n"
      " SG_ MAG_Y : 16|16@1- (0.05,0) [-1300|1300] \"uT\" A\n"
      " SG_ MAG_Z : 32|16@1- (0.05,0) [-1300|1300 \"uT\" A\n"  // line 4: broken
      " SG_ MAG_T : 48|8@1- (1,0) [0|0] \"\" A\n"
      "BO_ 273 OTHER: 8 A\n"
      " SG_ O : 0|8@1+ (1,0) [0|0] \"\" A\n"
      "CM_ SG_ 273 \"broken comment\";\n";  // line 8: harmless
  auto dbc = parse_dbc(text, "car.dbc");
  ASSERT_TRUE(dbc) << dbc.error();
  ASSERT_EQ(dbc->skipped.size(), 2u);
  auto uses_z = parse_mapping(one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}"));
  auto d = SampleDecoder::create(*dbc, *uses_z);
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().find("car.dbc:4: skipped SG_ MAG_Z of message ECOMPASS_MAG"),
            std::string::npos)
      << d.error();
  // The same database serves a mapping that does not touch the broken signal.
  auto other = parse_mapping(one_sensor("{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_T]}"));
  EXPECT_TRUE(SampleDecoder::create(*dbc, *other));
  // A skipped BO_ the mapping names: its line, not "no message of that name".
  auto bad_bo = parse_dbc(
      "BO_ 1073742096 ECOMPASS_MAG: 8 A\n SG_ MAG_X : 0|16@1- (1,0) [0|0] \"\" A\n", "car.dbc");
  ASSERT_TRUE(bad_bo);
  auto e = SampleDecoder::create(*bad_bo, *uses_z);
  EXPECT_NE(e.error().find(
                "car.dbc:1: skipped BO_ ECOMPASS_MAG with its 1 signal(s): message id 1073742096"),
            std::string::npos)
      << e.error();
}

// ---- several modules on one bus (issue 12)
// --------------------------------------------------------

namespace {
// Two reference modules on one bus: the second's messages at ids + 0x10 (ECOMPASS2_*).
std::string two_module_dbc() {
  auto text = [](const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  std::string second;
  std::istringstream in(text(kCanDir + "ecompass_module_classic.dbc"));
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("BO_ ", 0) == 0) {
      std::istringstream w(line.substr(4));
      unsigned id = 0;
      std::string rest;
      w >> id;
      std::getline(w, rest);
      const auto p = rest.find("ECOMPASS_");
      rest.replace(p, 9, "ECOMPASS2_");
      second += "BO_ " + std::to_string(id + 0x10) + rest + "\n";
    } else if (line.rfind(" SG_ ", 0) == 0) {
      second += line + "\n";
    }
  }
  return text(kCanDir + "ecompass_module_classic.dbc") + "\n" + second;
}

const char* kTwoModules = R"(modules:
  - sensor_id: 1
    name: front
    messages:
      - message: ECOMPASS_MAG
        counter: MAG_COUNTER
        crc: {signal: MAG_CRC, data_id: 0x0110}
        sensors:
          - {kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}
  - sensor_id: 2
    name: rear
    mounting: {rpy_deg: [0, 0, 180]}
    messages:
      - message: ECOMPASS2_MAG
        counter: MAG_COUNTER
        crc: {signal: MAG_CRC, data_id: 0x0120}
        sensors:
          - {kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}
      - message: ECOMPASS2_ACCEL
        sensors:
          - {kind: accel, unit: g, axes: [ACC_X, ACC_Y, ACC_Z]}
)";
}  // namespace

TEST(MappingModules, OneMappingServesSeveralModulesOnOneBus) {
  auto dbc = parse_dbc(two_module_dbc(), "two.dbc", DbcParseOptions{true});
  ASSERT_TRUE(dbc) << dbc.error();
  auto map = parse_mapping(kTwoModules, "two.yaml");
  ASSERT_TRUE(map) << map.error();
  const Mapping& m = *map;
  ASSERT_EQ(m.modules.size(), 2u);
  EXPECT_EQ(m.modules[0].sensor_id, 1u);
  EXPECT_EQ(m.modules[0].name, "front");
  EXPECT_EQ(m.find_module(2)->name, "rear");
  EXPECT_EQ(m.find_module(3), nullptr);
  ASSERT_EQ(m.messages.size(), 3u);

  auto enc = SampleEncoder::create(*dbc, m);
  auto dec = SampleDecoder::create(*dbc, m);
  ASSERT_TRUE(enc && dec) << enc.error() << dec.error();
  BodyValues v;
  v.mag = Eigen::Vector3d(20, -3, 40);
  v.accel = Eigen::Vector3d(0, 0, -9.80665);
  std::vector<SensorSample> out;
  EXPECT_EQ(dec->decode(enc->encode("ECOMPASS_MAG", v, 10), out), FrameVerdict::kDecoded);
  EXPECT_EQ(dec->decode(enc->encode("ECOMPASS2_MAG", v, 11), out), FrameVerdict::kDecoded);
  EXPECT_EQ(dec->decode(enc->encode("ECOMPASS2_ACCEL", v, 12), out), FrameVerdict::kDecoded);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].sensor_id, 1u);
  EXPECT_EQ(out[1].sensor_id, 2u);
  EXPECT_EQ(out[2].sensor_id, 2u);
  EXPECT_EQ(out[2].kind, SensorKind::kAccel);
  for (const auto& s : {out[0], out[1]})
    EXPECT_NEAR((s.value - *v.mag).norm(), 0, 0.05);  // body frame each
  // The second module's data id differs: its frame copied onto the first module's id fails.
  CanFrame copied = enc->encode("ECOMPASS2_MAG", v, 13);
  copied.id = 0x110;
  EXPECT_EQ(dec->decode(copied, out), FrameVerdict::kCrcError);
}

TEST(MappingModules, OneModuleFilesKeepWorkingAndModulesAreChecked) {
  auto classic = load_mapping(kCanDir + "ecompass_module_classic.yaml");
  ASSERT_TRUE(classic) << classic.error();
  ASSERT_EQ(classic->modules.size(), 1u);
  EXPECT_EQ(classic->modules[0].sensor_id, 1u);
  EXPECT_EQ(classic->modules[0].name, "");
  const std::string mag = "{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}";
  struct Case {
    std::string yaml;
    std::string words;
  };
  const std::vector<Case> cases = {
      {"modules:\n  - sensor_id: 1\n    messages: [{message: A, sensors: [" + mag +
           "]}]\n"
           "  - sensor_id: 1\n    messages: [{message: B, sensors: [" +
           mag + "]}]\n",
       "modules[1].sensor_id: 1 is also modules[0]'s"},
      {"modules:\n  - messages: [{message: A, sensors: [" + mag + "]}]\n",
       "modules[0].sensor_id: missing"},
      {"sensor_id: 1\nmodules:\n  - sensor_id: 1\n    messages: [{message: A, sensors: [" + mag +
           "]}]\n",
       "not both"},
      {"messages:\n  - {message: A, sensors: [" + mag + "]}\n  - {message: B, sensors: [" + mag +
           "]}\n",
       "sensor_id 1 has two mag sensors (the second in message B)"},
  };
  for (const auto& c : cases) {
    auto r = parse_mapping(c.yaml, "m.yaml");
    ASSERT_FALSE(r) << c.yaml;
    EXPECT_NE(r.error().find(c.words), std::string::npos) << r.error();
  }
}
