// Cross-check of the DBC codec against an independent implementation: Debian's python3-canmatrix
// (tests/unit/transport_canmatrix_check.py) encodes random frames from the same DBC and our
// decoder must get the same physical values; and frames we encode decode the same in canmatrix.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "ecompass/transport/candump.hpp"
#include "ecompass/transport/dbc.hpp"
#include "process.hpp"

using namespace ecompass::transport;

namespace {

const std::string kScript =
    std::string(ECOMPASS_SOURCE_DIR) + "/tests/unit/transport_canmatrix_check.py";
const std::vector<std::string> kDbcs = {
    std::string(ECOMPASS_TEST_DATA) + "/transport/codec_test.dbc",
    std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/ecompass_module_classic.dbc",
    std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/ecompass_module_fd.dbc"};

std::string canmatrix_missing() {
  if (std::system("/usr/bin/python3 -c 'import canmatrix.formats' >/dev/null 2>&1") != 0)
    return "python3-canmatrix not installed (apt-get install python3-canmatrix)";
  return {};
}

int run(const std::vector<std::string>& argv, const std::string& log) {
  ecompass::test::ChildProcess p(argv, log);
  auto rc = p.wait_for(std::chrono::seconds(60));
  return rc ? *rc : -1;
}

bool close(double a, double b) {
  return std::abs(a - b) <= 1e-6 * std::max(1.0, std::abs(b));
}

}  // namespace

TEST(CanmatrixCrossCheck, FramesEncodedByCanmatrixDecodeToTheSameValues) {
  if (auto why = canmatrix_missing(); !why.empty()) GTEST_SKIP() << why;
  const std::string dir = ecompass::test::make_temp_dir("canmatrix_enc");
  for (std::size_t k = 0; k < kDbcs.size(); ++k) {
    const std::string log = dir + "/f" + std::to_string(k) + ".log";
    const std::string json = dir + "/f" + std::to_string(k) + ".json";
    ASSERT_EQ(
        run({"/usr/bin/python3", kScript, "encode", kDbcs[k], log, json, std::to_string(11 + k)},
            dir + "/py.txt"),
        0)
        << kDbcs[k];
    auto db = load_dbc(kDbcs[k]);
    ASSERT_TRUE(db) << db.error();
    const auto expected = nlohmann::json::parse(std::ifstream(json));
    CandumpReader reader(log);
    CandumpRecord rec;
    std::size_t i = 0, compared = 0;
    while (reader.next(rec)) {
      ASSERT_LT(i, expected.size());
      const auto& e = expected[i++];
      const DbcMessage* m = db->find_message(rec.frame.id, rec.frame.extended);
      ASSERT_NE(m, nullptr) << format_candump_frame(rec.frame);
      EXPECT_EQ(m->name, e["message"].get<std::string>());
      const auto ours = decode_message(*m, rec.frame);
      for (const auto& [name, value] : e["values"].items()) {
        ASSERT_TRUE(ours.count(name)) << m->name << "." << name;
        EXPECT_TRUE(close(ours.at(name), value.get<double>()))
            << m->name << "." << name << ": ours " << ours.at(name) << ", canmatrix "
            << value.get<double>();
        ++compared;
      }
    }
    EXPECT_EQ(reader.malformed(), 0u);
    EXPECT_EQ(i, expected.size());
    EXPECT_GT(compared, 50u);
  }
}

TEST(CanmatrixCrossCheck, FramesWeEncodeDecodeTheSameInCanmatrix) {
  if (auto why = canmatrix_missing(); !why.empty()) GTEST_SKIP() << why;
  const std::string dir = ecompass::test::make_temp_dir("canmatrix_dec");
  std::mt19937_64 rng(99);
  for (std::size_t k = 0; k < kDbcs.size(); ++k) {
    auto db = load_dbc(kDbcs[k]);
    ASSERT_TRUE(db) << db.error();
    const std::string log = dir + "/g" + std::to_string(k) + ".log";
    const std::string json = dir + "/g" + std::to_string(k) + ".json";
    std::vector<std::map<std::string, double>> sent;
    {
      std::ofstream out(log);
      CandumpWriter w(out);
      for (int rep = 0; rep < 20; ++rep) {
        for (const auto& m : db->messages) {
          std::map<std::string, double> values;
          std::optional<std::uint64_t> mux;
          if (const DbcSignal* ms = m.multiplexor()) {
            mux = rng() % 2;
            values[ms->name] = static_cast<double>(*mux);
          }
          for (const auto& s : m.signals) {
            if (s.is_multiplexor || (s.multiplex_value && *s.multiplex_value != *mux)) continue;
            if (s.value_type != SignalValueType::kInteger) {
              values[s.name] = static_cast<double>(
                  static_cast<float>(std::uniform_real_distribution<>(-100, 100)(rng)));
              continue;
            }
            const std::uint64_t mask = s.length >= 64 ? ~0ull : ((1ull << s.length) - 1);
            std::uint64_t raw = rng() & mask;
            if (s.is_signed && (raw >> (s.length - 1)) & 1) raw |= ~mask;
            values[s.name] = raw_to_physical(s, raw);
          }
          CanFrame f = encode_message(m, values);
          f.stamp_ns = 1'000'000'000 + rep * 1000;
          w.write(f, "can0");
          sent.push_back(values);
        }
      }
    }
    ASSERT_EQ(run({"/usr/bin/python3", kScript, "decode", kDbcs[k], log, json}, dir + "/py.txt"),
              0);
    const auto got = nlohmann::json::parse(std::ifstream(json));
    ASSERT_EQ(got.size(), sent.size());
    for (std::size_t i = 0; i < sent.size(); ++i) {
      for (const auto& [name, value] : sent[i]) {
        ASSERT_TRUE(got[i]["values"].contains(name)) << kDbcs[k] << " frame " << i << " " << name;
        const double theirs = got[i]["values"][name].get<double>();
        EXPECT_TRUE(close(theirs, value)) << name << ": ours " << value << ", canmatrix " << theirs;
      }
    }
  }
}
