// `ecompass decode` as a child process: a log made by SampleEncoder (with malformed lines, an
// unknown id, a corrupt frame) -> CSV rows in the body frame, empty cells for missing sensors.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <tuple>

#include "csv_table.hpp"
#include "ecompass/transport/candump.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"
#include "process.hpp"

using namespace ecompass::transport;

namespace {
const std::string kCanDir = std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/";

// The reference module's classic encoder (throws if the deploy/can files do not load).
SampleEncoder classic_encoder() {
  auto dbc = load_dbc(kCanDir + "ecompass_module_classic.dbc");
  auto map = load_mapping(kCanDir + "ecompass_module_classic.yaml");
  if (!dbc || !map) throw std::runtime_error(dbc.error() + map.error());
  auto enc = SampleEncoder::create(*dbc, *map);
  if (!enc) throw std::runtime_error(enc.error());
  return std::move(*enc);
}

// dir/car.dbc: the reference module's classic DBC with `extra` appended (a broken or hostile
// line, as a real vehicle's DBC may hold). Returns its path.
std::string write_reference_dbc_plus(const std::string& dir, const std::string& extra) {
  std::ofstream(dir + "/car.dbc") << ecompass::test::read_text(kCanDir +
                                                               "ecompass_module_classic.dbc")
                                  << extra;
  return dir + "/car.dbc";
}

// dir/in.log: one magnetometer frame of the reference module, then `extra` lines.
void write_one_mag_frame_log(const std::string& dir, SampleEncoder& encoder,
                             const std::string& extra = "") {
  BodyValues v;
  v.mag = Eigen::Vector3d(20.0, -3.0, 40.0);
  std::ofstream(dir + "/in.log") << format_candump_line(encoder.encode("ECOMPASS_MAG", v,
                                                                       1'700'000'000'000'000'000),
                                                        "can0")
                                 << '\n'
                                 << extra;
}

// `ecompass ARGS...` run to its end (at most 60 s), its output kept in `output_path`: the exit
// code (-1: did not end) and what it printed.
std::pair<int, std::string> run_ecompass(std::vector<std::string> args,
                                         const std::string& output_path) {
  args.insert(args.begin(), ecompass::test::bin("ecompass"));
  ecompass::test::ChildProcess p(args, output_path);
  const auto rc = p.wait_for(std::chrono::seconds(60));
  return {rc.value_or(-1), p.output()};
}
}  // namespace

TEST(DecodeCli, LogToBodyFrameCsv) {
  SampleEncoder encoder = classic_encoder();
  const std::string dir = ecompass::test::make_temp_dir("decode_cli");
  const std::string log = dir + "/in.log";
  const std::string csv = dir + "/out.csv";
  BodyValues v;
  v.mag = Eigen::Vector3d(20.0, -3.0, 40.0);
  v.accel = Eigen::Vector3d(0.0, 0.0, -9.80665);
  v.gyro = Eigen::Vector3d(0.1, 0.0, -0.1);
  const std::int64_t t0 = 1'700'000'000'000'000'000;
  {
    std::ofstream out(log);
    CandumpWriter w(out);
    // 10 steps of 5 ms: accel + gyro every step (100 us apart), mag every second step.
    for (int i = 0; i < 10; ++i) {
      const std::int64_t t = t0 + i * 5'000'000LL;
      w.write(encoder.encode("ECOMPASS_ACCEL", v, t), "can0");
      w.write(encoder.encode("ECOMPASS_GYRO", v, t + 100'000), "can0");
      if (i % 2 == 0) w.write(encoder.encode("ECOMPASS_MAG", v, t + 200'000), "can0");
      if (i == 3) out << "this line is broken\n";
      if (i == 4) out << "(1700000000.020300) can0 7FF#00\n";  // unknown id
      if (i == 6) {
        CanFrame bad = encoder.encode("ECOMPASS_MAG", v, t + 300'000);
        bad.data[0] ^= 1;  // CRC fails
        w.write(bad, "can0");
      }
    }
  }
  ecompass::test::ChildProcess p(
      {ecompass::test::bin("ecompass"), "decode", "--input", log, "--output", csv},
      dir + "/stderr.txt");
  auto rc = p.wait_for(std::chrono::seconds(30));
  ASSERT_TRUE(rc);
  const std::string out = p.output();
  EXPECT_EQ(*rc, 0) << out;
  EXPECT_NE(out.find("in.log:11:"), std::string::npos) << out;  // the broken line's number
  EXPECT_NE(out.find("unknown_id 1"), std::string::npos) << out;
  EXPECT_NE(out.find("crc_errors 1"), std::string::npos) << out;

  auto table = ecompass::cli::read_csv(csv);
  ASSERT_TRUE(table) << table.error();
  const auto& t = *table;
  EXPECT_EQ(t.header, (std::vector<std::string>{"t_s", "acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y",
                                                "gyr_z", "mag_x", "mag_y", "mag_z"}));
  ASSERT_EQ(t.rows(), 10u);
  for (std::size_t r = 0; r < 10; ++r) {
    EXPECT_NEAR(t.column("t_s")[r], 0.005 * static_cast<double>(r), 1e-9) << r;
    EXPECT_NEAR(t.column("acc_z")[r], -9.80665, 9.80665 / 4096) << r;
    EXPECT_NEAR(t.column("gyr_x")[r], 0.1, 0.0006) << r;
    if (r % 2 == 0) {
      EXPECT_NEAR(t.column("mag_x")[r], 20.0, 0.026) << r;
      EXPECT_NEAR(t.column("mag_z")[r], 40.0, 0.026) << r;
    } else {
      EXPECT_TRUE(std::isnan(t.column("mag_x")[r])) << "row " << r << " has no mag sample";
    }
  }
}

TEST(DecodeCli, BadArgumentsFail) {
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_bad");
  {
    ecompass::test::ChildProcess p({ecompass::test::bin("ecompass"), "decode", "--input",
                                    dir + "/missing.log", "--output", dir + "/o.csv"},
                                   dir + "/e1.txt");
    auto rc = p.wait_for(std::chrono::seconds(30));
    ASSERT_TRUE(rc);
    EXPECT_EQ(*rc, 1);
    EXPECT_NE(p.output().find("missing.log"), std::string::npos) << p.output();
  }
  {
    std::ofstream(dir + "/bad.dbc") << "BO_ 1 X: 8 A\n SG_ broken\n";
    std::ofstream(dir + "/in.log") << "(1.0) can0 110#00\n";
    ecompass::test::ChildProcess p(
        {ecompass::test::bin("ecompass"), "decode", "--input", dir + "/in.log", "--output",
         dir + "/o.csv", "--dbc", dir + "/bad.dbc"},
        dir + "/e2.txt");
    auto rc = p.wait_for(std::chrono::seconds(30));
    ASSERT_TRUE(rc);
    EXPECT_EQ(*rc, 1);
    EXPECT_NE(p.output().find("bad.dbc:2:"), std::string::npos) << p.output();
  }
}

// A mapping whose data_id does not match the module's fails every CRC of that message: decode
// used to write a CSV without the magnetometer's columns, exit 0.
TEST(DecodeCli, AMappedMessageNoneOfWhoseFramesDecodeIsAnError) {
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_none");
  auto run = [&](const std::vector<std::string>& args, const std::string& name) {
    ecompass::test::ChildProcess p(args, dir + "/" + name);
    const auto rc = p.wait_for(std::chrono::seconds(30));
    return std::make_pair(rc.value_or(-1), p.output());
  };
  const auto [src, sout] = run({ecompass::test::bin("ecompass"), "sim", "--scenario", "static",
                                "--duration", "2", "--output", dir + "/in.log"},
                               "sim.txt");
  ASSERT_EQ(src, 0) << sout;
  std::string mapping = ecompass::test::read_text(kCanDir + "ecompass_module_classic.yaml");
  const std::string right = "data_id: 0x0110";
  ASSERT_NE(mapping.find(right), std::string::npos);
  mapping.replace(mapping.find(right), right.size(), "data_id: 0x0111");
  std::ofstream(dir + "/wrong.yaml") << mapping;
  const auto [rc, out] = run({ecompass::test::bin("ecompass"), "decode", "--input", dir + "/in.log",
                              "--output", dir + "/o.csv", "--mapping", dir + "/wrong.yaml"},
                             "decode.txt");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("CAN id 0x110: none of its"), std::string::npos) << out;
  EXPECT_NE(out.find("CRC error"), std::string::npos) << out;
  EXPECT_FALSE(std::ifstream(dir + "/o.csv").good()) << "a failed decode wrote its CSV";
}

// The time rules at decode's input: /dev/zero is refused at the line bound (it used to grow
// memory until bad_alloc), and a block replayed into the log after the counter resynchronised is
// dropped by its stamps, with one warning naming the first such line.
TEST(DecodeCli, DevZeroIsRefusedAtTheLineBound) {
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_zero");
  ecompass::test::ChildProcess p({ecompass::test::bin("ecompass"), "decode", "--input", "/dev/zero",
                                  "--output", dir + "/o.csv"},
                                 dir + "/e.txt");
  auto rc = p.wait_for(std::chrono::seconds(30));
  ASSERT_TRUE(rc) << "decode --input /dev/zero did not end";
  EXPECT_EQ(*rc, 1);
  EXPECT_NE(p.output().find("/dev/zero:1: line longer than 4096 bytes"), std::string::npos)
      << p.output();
}

TEST(DecodeCli, AReplayedBlockIsDroppedByItsStamps) {
  SampleEncoder encoder = classic_encoder();
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_replay");
  BodyValues v;
  v.mag = Eigen::Vector3d(20.0, -3.0, 40.0);
  const std::int64_t t0 = 1'700'000'000'000'000'000;
  std::vector<std::string> lines;
  for (int i = 0; i < 20; ++i)
    lines.push_back(
        format_candump_line(encoder.encode("ECOMPASS_MAG", v, t0 + i * 10'000'000LL), "can0"));
  {
    std::ofstream out(dir + "/in.log");
    for (const auto& l : lines) out << l << '\n';
    // Frames 5..14 again: after 3 counter rejects the E2E check resynchronises and would accept
    // the other 7 as new samples, stamped in the past.
    for (int i = 5; i < 15; ++i) out << lines[static_cast<std::size_t>(i)] << '\n';
  }
  ecompass::test::ChildProcess p({ecompass::test::bin("ecompass"), "decode", "--input",
                                  dir + "/in.log", "--output", dir + "/o.csv"},
                                 dir + "/e.txt");
  auto rc = p.wait_for(std::chrono::seconds(30));
  ASSERT_TRUE(rc);
  EXPECT_EQ(*rc, 0) << p.output();
  EXPECT_NE(p.output().find("in.log:21:"), std::string::npos) << p.output();
  EXPECT_NE(p.output().find("10 records dropped in all (time_not_increasing)"), std::string::npos)
      << p.output();
  auto table = ecompass::cli::read_csv(dir + "/o.csv");
  ASSERT_TRUE(table) << table.error();
  EXPECT_EQ(table->rows(), 20u);
}

// One frame stamped far ahead (year 2096) among a stream's records. Refused by its CRC, it is
// untrusted and no longer sets the stream's clock: it used to, and the 19 records after it were
// dropped as "not after" it, exit 0 with 1 of 20 magnetometer rows. Valid (here the log's first
// record, so its counter starts the sequence), it does set the clock; then the stream keeps 1 of
// 21 records, and decode fails saying the stream's time is broken.
TEST(DecodeCli, OneFrameStampedFarAheadDoesNotTakeItsStreamWithIt) {
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_ahead");
  SampleEncoder encoder = classic_encoder();
  SampleEncoder other = classic_encoder();  // its own counter, so the stream's stays in sequence
  BodyValues v;
  v.mag = Eigen::Vector3d(20.0, -3.0, 40.0);
  const std::int64_t t0 = 1'700'000'000'000'000'000;
  CanFrame ahead = other.encode("ECOMPASS_MAG", v, 4'000'000'000'000'000'000);
  std::vector<std::string> lines;
  for (int i = 0; i < 20; ++i)
    lines.push_back(
        format_candump_line(encoder.encode("ECOMPASS_MAG", v, t0 + i * 10'000'000LL), "can0"));
  auto decode = [&](const std::string& name) {
    return run_ecompass(
        {"decode", "--input", dir + "/" + name + ".log", "--output", dir + "/" + name + ".csv"},
        dir + "/" + name + ".txt");
  };
  {
    CanFrame corrupt = ahead;
    corrupt.data[0] ^= 0x5A;  // its CRC fails
    std::ofstream log(dir + "/corrupt.log");
    for (std::size_t i = 0; i < lines.size(); ++i)
      log << lines[i] << '\n' << (i == 0 ? format_candump_line(corrupt, "can0") + "\n" : "");
  }
  const auto [rc, out] = decode("corrupt");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("crc_errors 1,"), std::string::npos) << out;
  EXPECT_EQ(out.find("time_not_increasing"), std::string::npos) << out;
  auto table = ecompass::cli::read_csv(dir + "/corrupt.csv");
  ASSERT_TRUE(table) << table.error();
  EXPECT_EQ(table->rows(), 20u);
  {
    std::ofstream log(dir + "/valid.log");
    log << format_candump_line(ahead, "can0") << '\n';
    for (const auto& l : lines) log << l << '\n';
  }
  const auto [vrc, vout] = decode("valid");
  EXPECT_EQ(vrc, 1) << vout;
  EXPECT_NE(vout.find("valid.log: can0 110: 20 of 21 records dropped"), std::string::npos) << vout;
  EXPECT_NE(vout.find("its time is broken"), std::string::npos) << vout;
}

// The sensor's saturation report reaches the user: decode counts the samples it flags, and
// names the first line of a saturated and of an out-of-range sample.
TEST(DecodeCli, SaturationReportedByTheSensorIsCounted) {
  SampleEncoder encoder = classic_encoder();
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_saturated");
  {
    std::ofstream log(dir + "/in.log");
    BodyValues v;
    v.mag = Eigen::Vector3d(20.0, -3.0, 40.0);
    for (int i = 0; i < 10; ++i) {
      v.saturated[static_cast<std::size_t>(SensorKind::kMag)] = i >= 6;
      if (i == 9) v.mag = Eigen::Vector3d(1500.0, -3.0, 40.0);  // past the DBC's [-1300|1300]
      log << format_candump_line(
                 encoder.encode("ECOMPASS_MAG", v, 1'700'000'000'000'000'000 + i * 10'000'000LL),
                 "can0")
          << '\n';
    }
  }
  const auto [rc, out] = run_ecompass(
      {"decode", "--input", dir + "/in.log", "--output", dir + "/o.csv"}, dir + "/e.txt");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("saturated 4,"), std::string::npos) << out;
  // The CSV has no flags column, so the first line of each is named (they used to be counted
  // only).
  EXPECT_NE(out.find("in.log:7: the sensor reported saturation"), std::string::npos) << out;
  EXPECT_NE(out.find("in.log:10: a value outside its DBC signal's range"), std::string::npos)
      << out;
}

// A hostile file's escape sequences are quoted, never sent to the terminal: a DBC statement and
// a candump line holding ESC (colour) and OSC (window title) came out verbatim in the warnings.
TEST(DecodeCli, EscapeSequencesFromTheFilesAreQuotedNotSent) {
  SampleEncoder encoder = classic_encoder();
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_escapes");
  write_reference_dbc_plus(dir, "\nBO_ 999 \x1b[31mRED\x1b]0;pwned\x07: 8 A\n");
  write_one_mag_frame_log(dir, encoder, "(1700000001.000000) can0 1\x1b[2J0#00\n");
  const auto [rc, out] = run_ecompass(
      {"decode", "--input", dir + "/in.log", "--output", dir + "/o.csv", "--dbc", dir + "/car.dbc"},
      dir + "/e.txt");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(out.find('\x1b'), std::string::npos) << "a raw ESC reached the terminal";
  EXPECT_EQ(out.find('\x07'), std::string::npos) << "a raw BEL reached the terminal";
  EXPECT_NE(out.find("\\x1B[31mRED"), std::string::npos) << out;
  EXPECT_NE(out.find("1\\x1B[2J0"), std::string::npos) << out;
}

// The same DBC given to `sim`: it used to be loaded without a word about what was skipped.
TEST(DecodeCli, SimSaysWhatItsDbcSkipped) {
  const std::string dir = ecompass::test::make_temp_dir("sim_cli_dbc");
  write_reference_dbc_plus(dir, "\nCM_ SG_ 273 \"a comment without its signal name\";\n");
  const std::string lines = std::to_string(
      ecompass::test::count_occurrences(ecompass::test::read_text(dir + "/car.dbc"), "\n"));
  ecompass::test::ChildProcess p(
      {ecompass::test::bin("ecompass"), "sim", "--scenario", "static", "--duration", "1",
       "--output", dir + "/o.log", "--dbc", dir + "/car.dbc", "--mapping",
       kCanDir + "ecompass_module_classic.yaml"},
      dir + "/sim.txt");
  EXPECT_EQ(p.wait_for(std::chrono::seconds(30)).value_or(-1), 0) << p.output();
  EXPECT_NE(p.output().find("ecompass sim: warning: "), std::string::npos) << p.output();
  EXPECT_NE(p.output().find("car.dbc:" + lines + ": skipped CM_"), std::string::npos) << p.output();
}

// The summary names the frames it wrote: an FD DBC given without --fd was called "classic CAN".
TEST(DecodeCli, SimNamesTheKindOfFramesItWrote) {
  const std::string dir = ecompass::test::make_temp_dir("sim_cli_fd");
  ecompass::test::ChildProcess p(
      {ecompass::test::bin("ecompass"), "sim", "--scenario", "static", "--duration", "1",
       "--output", dir + "/o.log", "--dbc", kCanDir + "ecompass_module_fd.dbc", "--mapping",
       kCanDir + "ecompass_module_fd.yaml", "--mag-rate", "200", "--accel-rate", "200",
       "--gyro-rate", "200"},
      dir + "/sim.txt");
  EXPECT_EQ(p.wait_for(std::chrono::seconds(30)).value_or(-1), 0) << p.output();
  EXPECT_NE(p.output().find("frames (CAN FD)"), std::string::npos) << p.output();
}

// decode --fd reads the reference module's CAN FD variant (as reader --fd); a log of one frame
// kind read with the other's description names the option that fixes it (it only said that
// nothing decoded).
TEST(DecodeCli, TheFdVariantIsAnOptionAndAWrongVariantIsNamed) {
  const std::string dir = ecompass::test::make_temp_dir("decode_fd");
  for (const bool fd : {true, false}) {
    std::vector<std::string> sim = {"sim",
                                    "--scenario",
                                    "static",
                                    "--duration",
                                    "1",
                                    "--output",
                                    dir + (fd ? "/fd.log" : "/classic.log")};
    if (fd) sim.push_back("--fd");
    ASSERT_EQ(run_ecompass(sim, dir + "/sim.txt").first, 0);
  }
  auto [ok, ok_out] = run_ecompass(
      {"decode", "--fd", "--input", dir + "/fd.log", "--output", dir + "/fd.csv"}, dir + "/d.txt");
  EXPECT_EQ(ok, 0) << ok_out;
  const auto rows = ecompass::cli::read_csv(dir + "/fd.csv");
  ASSERT_TRUE(rows) << rows.error();
  EXPECT_GT(rows->column("mag_x").size(), 90u);
  EXPECT_EQ(rows->column("gyr_x").size(), rows->column("mag_x").size());
  auto [classic, classic_out] = run_ecompass(
      {"decode", "--input", dir + "/fd.log", "--output", dir + "/x.csv"}, dir + "/d.txt");
  EXPECT_EQ(classic, 1);
  EXPECT_NE(classic_out.find("holds CAN FD frames"), std::string::npos) << classic_out;
  EXPECT_NE(classic_out.find("is --fd"), std::string::npos) << classic_out;
  auto [wrong_fd, wrong_out] =
      run_ecompass({"decode", "--fd", "--input", dir + "/classic.log", "--output", dir + "/x.csv"},
                   dir + "/d.txt");
  EXPECT_EQ(wrong_fd, 1);
  EXPECT_NE(wrong_out.find("drop --fd"), std::string::npos) << wrong_out;
  auto [both, both_out] = run_ecompass(
      {"decode", "--fd", "--dbc", "x.dbc", "--input", dir + "/fd.log", "--output", dir + "/x.csv"},
      dir + "/d.txt");
  EXPECT_EQ(both, 2) << both_out;
}

// A real-vehicle-style DBC: the reference module plus one harmless broken line. decode loads it
// with a warning naming file:line and the count; --strict-dbc refuses it as before.
TEST(DecodeCli, AHarmlessBrokenDbcLineIsSkippedUnlessStrict) {
  SampleEncoder encoder = classic_encoder();
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_dbc");
  write_reference_dbc_plus(dir, "\nCM_ SG_ 273 \"a comment without its signal name\";\n");
  write_one_mag_frame_log(dir, encoder);
  const std::string lines = std::to_string(
      ecompass::test::count_occurrences(ecompass::test::read_text(dir + "/car.dbc"), "\n"));
  auto run = [&](bool strict, const std::string& name) {
    std::vector<std::string> args = {ecompass::test::bin("ecompass"),
                                     "decode",
                                     "--input",
                                     dir + "/in.log",
                                     "--output",
                                     dir + "/o.csv",
                                     "--dbc",
                                     dir + "/car.dbc"};
    if (strict) args.push_back("--strict-dbc");
    ecompass::test::ChildProcess p(args, dir + "/" + name);
    auto rc = p.wait_for(std::chrono::seconds(30));
    return std::make_pair(rc.value_or(-1), p.output());
  };
  const auto [rc, out] = run(false, "tolerant.txt");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("car.dbc:" + lines + ": skipped CM_"), std::string::npos) << out;
  EXPECT_NE(out.find("1 malformed statement(s) skipped in all"), std::string::npos) << out;
  const auto [src, sout] = run(true, "strict.txt");
  EXPECT_EQ(src, 1) << sout;
  EXPECT_NE(sout.find("car.dbc:" + lines + ":"), std::string::npos) << sout;
}

// The DBC's unit is compared with the mapping's whichever way the DBC spells micro: the
// Windows-1252 byte CANdb++ writes (0xB5), the Greek mu, or with a blank after it. Each used to be
// an unknown unit, not compared, and a mapping saying nT decoded every field 1000 times too weak,
// exit 0.
TEST(DecodeCli, TheDbcsUnitIsComparedInEverySpellingOfMicro) {
  SampleEncoder encoder = classic_encoder();
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_units");
  const std::string dbc = ecompass::test::read_text(kCanDir + "ecompass_module_classic.dbc");
  std::string mapping = ecompass::test::read_text(kCanDir + "ecompass_module_classic.yaml");
  const auto at = mapping.find("unit: uT");
  ASSERT_NE(at, std::string::npos);
  std::ofstream(dir + "/nT.yaml") << mapping.replace(at, 8, "unit: nT");
  write_one_mag_frame_log(dir, encoder);
  for (const std::string unit : {"\xB5T", "\xCE\xBCT", "uT "}) {
    std::string spelled = dbc;
    for (auto p = spelled.find("\"uT\""); p != std::string::npos; p = spelled.find("\"uT\"", p))
      spelled.replace(p, 4, "\"" + unit + "\"");
    std::ofstream(dir + "/car.dbc") << spelled;
    const auto [rc, out] =
        run_ecompass({"decode", "--input", dir + "/in.log", "--output", dir + "/o.csv", "--dbc",
                      dir + "/car.dbc", "--mapping", dir + "/nT.yaml"},
                     dir + "/nT.txt");
    EXPECT_EQ(rc, 1) << unit << ": " << out;
    EXPECT_NE(out.find("in the DBC but the mapping says unit 'nT'"), std::string::npos)
        << unit << ": " << out;
    // And the mapping's own unit agrees with it.
    const auto [ok, okout] = run_ecompass({"decode", "--input", dir + "/in.log", "--output",
                                           dir + "/o.csv", "--dbc", dir + "/car.dbc"},
                                          dir + "/uT.txt");
    EXPECT_EQ(ok, 0) << unit << ": " << okout;
  }
}

// An interface name with a space or '#' used to be written into the log, which decode then could
// not read: CandumpWriter refuses it where the log is written, and sim writes no log.
TEST(DecodeCli, SimRefusesAnInterfaceNameThatWouldNotReadBack) {
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_iface");
  for (const std::string name : {"can 0", "can#0"}) {
    ecompass::test::ChildProcess p({ecompass::test::bin("ecompass"), "sim", "--duration", "0.1",
                                    "--output", dir + "/s.log", "--interface-name", name},
                                   dir + "/e.txt");
    auto rc = p.wait_for(std::chrono::seconds(30));
    ASSERT_TRUE(rc);
    EXPECT_NE(*rc, 0) << name << ": " << p.output();
    EXPECT_NE(p.output().find("interface name '" + name + "'"), std::string::npos) << p.output();
    EXPECT_FALSE(std::ifstream(dir + "/s.log").good()) << name;
  }
}

// One CSV is one sensor module on one bus: samples of two modules, or of one module logged on two
// interfaces, used to interleave as one sensor without a word. And a module without a gyroscope
// gives no gyr_* columns, so that `fuse` runs its gyro-free KF on the output.
TEST(DecodeCli, OneCsvHoldsOneModuleOfOneInterfaceAndOnlyItsSensorsColumns) {
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_one");
  auto run = [&](const std::vector<std::string>& args, const std::string& name) {
    return run_ecompass(args, dir + "/" + name);
  };
  ASSERT_EQ(run({"sim", "--duration", "2", "--output", dir + "/a.log"}, "sim.txt").first, 0);
  // The same log on two interfaces.
  {
    const std::string text = ecompass::test::read_text(dir + "/a.log");
    std::ofstream out(dir + "/two_if.log");
    std::istringstream in(text);
    std::string line;
    for (int i = 0; std::getline(in, line); ++i) {
      const auto at = line.find(" can0 ");
      out << (i % 2 == 1 && at != std::string::npos ? line.replace(at, 6, " can1 ") : line) << '\n';
    }
  }
  auto [rc, out] =
      run({"decode", "--input", dir + "/two_if.log", "--output", dir + "/o.csv"}, "two_if.txt");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("2 interfaces (can0, can1); choose one with --interface"), std::string::npos)
      << out;
  EXPECT_FALSE(std::ifstream(dir + "/o.csv").good());
  std::tie(rc, out) = run(
      {"decode", "--input", dir + "/two_if.log", "--output", dir + "/o.csv", "--interface", "can1"},
      "can1.txt");
  EXPECT_EQ(rc, 0) << out;

  // Two modules in one mapping: the magnetometer is module 1, accel + gyro module 2.
  {
    std::ofstream(dir + "/two.yaml")
        << "modules:\n"
           "  - sensor_id: 1\n"
           "    messages:\n"
           "      - message: ECOMPASS_MAG\n"
           "        sensors: [{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}]\n"
           "  - sensor_id: 2\n"
           "    messages:\n"
           "      - message: ECOMPASS_ACCEL\n"
           "        sensors: [{kind: accel, unit: g, axes: [ACC_X, ACC_Y, ACC_Z]}]\n";
  }
  std::tie(rc, out) = run({"decode", "--input", dir + "/a.log", "--output", dir + "/o.csv",
                           "--mapping", dir + "/two.yaml"},
                          "two.txt");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("samples of 2 sensor modules (sensor_id 1, 2)"), std::string::npos) << out;
  EXPECT_NE(out.find("--sensor-id"), std::string::npos) << out;
  std::tie(rc, out) = run({"decode", "--input", dir + "/a.log", "--output", dir + "/o.csv",
                           "--mapping", dir + "/two.yaml", "--sensor-id", "1"},
                          "one.txt");
  ASSERT_EQ(rc, 0) << out;
  auto table = ecompass::cli::read_csv(dir + "/o.csv");
  ASSERT_TRUE(table) << table.error();
  EXPECT_EQ(table->header, (std::vector<std::string>{"t_s", "mag_x", "mag_y", "mag_z"}));

  // A module without a gyroscope: no gyr_* columns, and fuse takes the CSV (KF).
  {
    std::ofstream(dir + "/nogyro.yaml")
        << "messages:\n"
           "  - message: ECOMPASS_MAG\n"
           "    sensors: [{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}]\n"
           "  - message: ECOMPASS_ACCEL\n"
           "    sensors: [{kind: accel, unit: g, axes: [ACC_X, ACC_Y, ACC_Z]}]\n";
  }
  std::tie(rc, out) = run({"decode", "--input", dir + "/a.log", "--output", dir + "/ng.csv",
                           "--mapping", dir + "/nogyro.yaml"},
                          "nogyro.txt");
  ASSERT_EQ(rc, 0) << out;
  table = ecompass::cli::read_csv(dir + "/ng.csv");
  ASSERT_TRUE(table) << table.error();
  EXPECT_EQ(table->header, (std::vector<std::string>{"t_s", "acc_x", "acc_y", "acc_z", "mag_x",
                                                     "mag_y", "mag_z"}));
  std::tie(rc, out) =
      run({"fuse", "--input", dir + "/ng.csv", "--output", dir + "/h.csv"}, "fuse.txt");
  EXPECT_EQ(rc, 0) << out;
}

// Messages are found by name: a second message of one name (here before the real one) is skipped
// naming its line, so the mapping that names it is refused rather than decoding the wrong id.
TEST(DecodeCli, TwoMessagesOfOneNameAreNotDecodedByTheOrderOfTheFile) {
  const std::string dir = ecompass::test::make_temp_dir("decode_cli_dupname");
  {
    const std::string dbc = ecompass::test::read_text(kCanDir + "ecompass_module_classic.dbc");
    const auto at = dbc.find("BO_ 272 ECOMPASS_MAG");
    ASSERT_NE(at, std::string::npos);
    std::ofstream(dir + "/dup.dbc") << dbc.substr(0, at)
                                    << "BO_ 400 ECOMPASS_MAG: 8 X\n SG_ MAG_X : 0|16@1- (0.05,0) "
                                       "[-1300|1300] \"uT\" X\n\n"
                                    << dbc.substr(at);
  }
  auto run = [&](const std::vector<std::string>& args, const std::string& name) {
    return run_ecompass(args, dir + "/" + name);
  };
  ASSERT_EQ(run({"sim", "--duration", "1", "--output", dir + "/a.log"}, "sim.txt").first, 0);
  for (const bool strict : {false, true}) {
    std::vector<std::string> args = {"decode",       "--input", dir + "/a.log",  "--output",
                                     dir + "/o.csv", "--dbc",   dir + "/dup.dbc"};
    if (strict) args.push_back("--strict-dbc");
    const auto [rc, out] = run(args, strict ? "strict.txt" : "tolerant.txt");
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find("duplicate message name ECOMPASS_MAG"), std::string::npos) << out;
    EXPECT_FALSE(std::ifstream(dir + "/o.csv").good());
  }
}
