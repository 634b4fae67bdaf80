// candump log format: parse, write, round trip, malformed lines, replay pacing.
#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "ecompass/transport/candump.hpp"

using namespace ecompass::transport;

namespace {
// parse_candump_line into `r`: its error, empty when the line parsed (`r` then holds the record).
std::string parse_into(std::string_view line, CandumpRecord& r) {
  auto parsed = parse_candump_line(line);
  if (!parsed) return parsed.error();
  r = std::move(*parsed);
  return {};
}
}  // namespace

TEST(Candump, ParsesEveryFrameKind) {
  CandumpRecord r;
  ASSERT_EQ(parse_into("(1436509052.249713) can0 123#DEADBEEF", r), "");
  EXPECT_EQ(r.interface, "can0");
  EXPECT_EQ(r.frame.stamp_ns, 1436509052249713000LL);
  EXPECT_EQ(r.frame.id, 0x123u);
  EXPECT_FALSE(r.frame.extended);
  EXPECT_EQ(r.frame.len, 4);
  EXPECT_EQ(r.frame.data[0], 0xDE);
  EXPECT_EQ(r.frame.data[3], 0xEF);

  ASSERT_EQ(parse_into("(1.000000001) vcan1 12345678#00.11.22", r), "");
  EXPECT_TRUE(r.frame.extended);
  EXPECT_EQ(r.frame.id, 0x12345678u);
  EXPECT_EQ(r.frame.len, 3);
  EXPECT_EQ(r.frame.stamp_ns, 1'000'000'001);

  ASSERT_EQ(parse_into("(0.5) can0 456#R", r), "");
  EXPECT_TRUE(r.frame.remote);
  EXPECT_EQ(r.frame.len, 0);
  ASSERT_EQ(parse_into("(0.5) can0 456#R3", r), "");
  EXPECT_EQ(r.frame.len, 3);

  ASSERT_EQ(parse_into("(0.5) can0 1A0##3000102030405060708090A0B", r), "");
  EXPECT_TRUE(r.frame.fd);
  EXPECT_TRUE(r.frame.brs);
  EXPECT_TRUE(r.frame.esi);
  EXPECT_EQ(r.frame.len, 12);

  ASSERT_EQ(parse_into("(0.5) can0 20000080#0000000000000000", r), "");
  EXPECT_TRUE(r.frame.error);
  EXPECT_EQ(r.frame.id, 0x80u);

  ASSERT_EQ(parse_into("(0.5) can0 123#1122334455667788_F", r), "");
  EXPECT_EQ(r.frame.len, 8);
  // A trailing direction field (candump -x) is ignored.
  ASSERT_EQ(parse_into("(0.5) can0 123#11 R", r), "");
  ASSERT_EQ(parse_into("(0.5) can0 123#", r), "");
  EXPECT_EQ(r.frame.len, 0);
}

// A stream is what the time rule holds for: interface, id, id format and error flag, not data.
TEST(Candump, SameStreamComparesInterfaceIdFormatAndErrorFlagOnly) {
  const auto rec = [](const char* line) { return *parse_candump_line(line); };
  const CandumpRecord a = rec("(1.000000) can0 123#00");
  EXPECT_TRUE(same_stream(a, rec("(2.000000) can0 123#FFFF")));
  EXPECT_FALSE(same_stream(a, rec("(1.000000) can1 123#00")));
  EXPECT_FALSE(same_stream(a, rec("(1.000000) can0 124#00")));
  EXPECT_FALSE(same_stream(a, rec("(1.000000) can0 00000123#00")));  // extended id
  EXPECT_FALSE(same_stream(a, rec("(1.000000) can0 20000123#00")));  // an error frame
}

TEST(Candump, MalformedLinesHaveReasons) {
  CandumpRecord r;
  for (const char* bad :
       {"can0 123#00", "(abc.def) can0 123#00", "(1.5 can0 123#00", "(1.5) can0",
        "(1.5) can0 1234#00", "(1.5) can0 800#00", "(1.5) can0 123#0",
        "(1.5) can0 123#001122334455667788", "(1.5) can0 123##1001122334455667788",
        "(1.5) can0 123#R9", "(1.5) can0 123DEAD", "(1.5) can0 12G#00", "(1.5) can0 C0000000#00",
        "(1.5) can0 123#00_F", "(1.1234567890) can0 123#00"}) {
    EXPECT_NE(parse_into(bad, r), "") << bad;
  }
}

TEST(Candump, WriteMatchesCandumpAndRoundTrips) {
  CanFrame f;
  f.id = 0x123;
  f.len = 4;
  f.data = {0xDE, 0xAD, 0xBE, 0xEF};
  f.stamp_ns = 1436509052249713999LL;
  EXPECT_EQ(format_candump_line(f, "can0"), "(1436509052.249713) can0 123#DEADBEEF");
  f.fd = true;
  f.brs = true;
  EXPECT_EQ(format_candump_frame(f), "123##1DEADBEEF");
  f = CanFrame{};
  f.remote = true;
  f.id = 0x7FF;
  f.len = 2;
  EXPECT_EQ(format_candump_frame(f), "7FF#R2");
  f = CanFrame{};
  f.error = true;
  f.id = 0x40;
  f.len = 8;
  EXPECT_EQ(format_candump_frame(f), "20000040#0000000000000000");

  // Random frames of every kind through writer and reader.
  std::mt19937 rng(5);
  std::vector<CanFrame> frames;
  for (int i = 0; i < 500; ++i) {
    CanFrame g;
    const int kind = static_cast<int>(rng() % 5);
    g.extended = kind == 1;
    g.id = g.extended ? rng() & 0x1FFFFFFF : rng() & 0x7FF;
    g.fd = kind == 2;
    g.remote = kind == 3;
    g.error = kind == 4;
    if (g.error) g.id = rng() & 0x1FF;
    static const int fd_lens[] = {0, 1, 8, 12, 16, 20, 24, 32, 48, 64};
    g.len = static_cast<std::uint8_t>(g.fd ? fd_lens[rng() % 10] : rng() % 9);
    g.brs = g.fd && (rng() & 1);
    g.esi = g.fd && (rng() & 1);
    if (!g.remote)
      for (int k = 0; k < g.len; ++k)
        g.data[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(rng());
    g.stamp_ns = 1'600'000'000'000'000'000 + static_cast<std::int64_t>(i) * 1'234'000;  // whole us
    frames.push_back(g);
  }
  std::stringstream ss;
  CandumpWriter w(ss);
  for (const auto& g : frames) w.write(g, "vcan0");
  CandumpReader reader(ss);
  CandumpRecord rec;
  std::size_t i = 0;
  while (reader.next(rec)) {
    ASSERT_LT(i, frames.size());
    EXPECT_EQ(rec.frame, frames[i])
        << format_candump_frame(frames[i]) << " vs " << format_candump_frame(rec.frame);
    EXPECT_EQ(rec.interface, "vcan0");
    ++i;
  }
  EXPECT_EQ(i, frames.size());
  EXPECT_EQ(reader.malformed(), 0u);
}

TEST(Candump, ReaderSkipsAndReportsMalformedLinesByNumber) {
  std::istringstream in(
      "(1.000000) can0 110#0102\n"
      "\n"
      "# a comment\n"
      "garbage here\n"
      "(1.001000) can0 110#01020\n"
      "(1.002000) can0 111#0304\r\n"
      "(1.003000) can0 12X#00\n"
      "(1.004000) can0 112#05\n");
  CandumpReader reader(in, "test.log");
  std::vector<CandumpRecord> recs;
  CandumpRecord r;
  while (reader.next(r)) recs.push_back(r);
  ASSERT_EQ(recs.size(), 3u);
  EXPECT_EQ(recs[1].frame.id, 0x111u);
  EXPECT_EQ(recs[2].frame.id, 0x112u);
  EXPECT_EQ(reader.malformed(), 3u);
  ASSERT_EQ(reader.errors().size(), 3u);
  EXPECT_EQ(reader.errors()[0].line, 4u);
  EXPECT_EQ(reader.errors()[1].line, 5u);
  EXPECT_EQ(reader.errors()[2].line, 7u);
  EXPECT_EQ(reader.format_error(reader.errors()[2]).substr(0, 11), "test.log:7:");
  EXPECT_EQ(reader.lines_read(), 8u);
  CandumpReader missing("/nonexistent/file.log");
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(missing.open_error().find("/nonexistent/file.log"), std::string::npos);
  EXPECT_FALSE(missing.next(r));
}

// ---- the project's time rules at the candump input ----------------------------------------------

TEST(CandumpTime, StampsParseExactlyToIntegerNanoseconds) {
  CandumpRecord r;
  // 1.7e9 s with 9 decimals: a double keeps only ~16 significant digits of the 19.
  ASSERT_EQ(parse_into("(1700000000.123456789) can0 123#00", r), "");
  EXPECT_EQ(r.frame.stamp_ns, 1'700'000'000'123'456'789LL);
  ASSERT_EQ(parse_into("(4102444800.000000) can0 123#00", r), "");  // 2100-01-01, inclusive
  EXPECT_EQ(r.frame.stamp_ns, 4'102'444'800'000'000'000LL);
  ASSERT_EQ(parse_into("(0.000000) can0 123#00", r), "");
  EXPECT_EQ(r.frame.stamp_ns, 0);
}

// A log's stamp outside the range stops the reading (README "Time rules": fatal for a file); it
// used to be one malformed line skipped, and `decode` exited 0.
TEST(CandumpTime, AStampOutsideTheRangeEndsTheReadingAsTheFilesError) {
  std::istringstream in(
      "(1.000000) can0 110#0102\n"
      "(5000000000.000000) can0 110#0102\n"
      "(1.002000) can0 111#0304\n");
  CandumpReader reader(in, "late.log");
  CandumpRecord r;
  EXPECT_TRUE(reader.next(r));
  EXPECT_FALSE(reader.next(r));
  EXPECT_EQ(reader.fatal_error().rfind("late.log:2: timestamp 5000000000.000000 out of range", 0),
            0u)
      << reader.fatal_error();
  EXPECT_EQ(reader.malformed(), 0u);
  std::istringstream bad("(1.000000) can0 110#0102\n(12x.0) can0 110#01\n(2.0) can0 110#01\n");
  CandumpReader garbled(bad, "bad.log");
  int n = 0;
  while (garbled.next(r)) ++n;
  EXPECT_EQ(n, 2);  // a stamp that is not a number stays a malformed line
  EXPECT_TRUE(garbled.fatal_error().empty());
  EXPECT_EQ(garbled.malformed(), 1u);
}

TEST(CandumpTime, StampsOutsideTheValidRangeAreRefusedNamingTheValue) {
  CandumpRecord r;
  for (const char* stamp : {"4102444800.000001", "5000000000.000000", "-1.000000", "-0.500000",
                            "99999999999999999999999.0"}) {
    const std::string err = parse_into("(" + std::string(stamp) + ") can0 123#00", r);
    EXPECT_NE(err.find("out of range"), std::string::npos) << stamp << ": " << err;
    EXPECT_NE(err.find(stamp), std::string::npos) << stamp << ": " << err;
  }
}

TEST(CandumpTime, NonIncreasingStampsPerStreamAreDroppedAndCountedWithTheFirstLine) {
  std::istringstream in(
      "(1.000000) can0 110#01\n"
      "(1.000000) can0 111#02\n"  // another id: its own stream
      "(1.000000) can0 110#03\n"  // line 3: equal -> dropped
      "(0.500000) can0 110#04\n"  // earlier -> dropped
      "(1.000000) can1 110#05\n"  // another interface: its own stream
      "(1.000001) can0 110#06\n"
      "(1.000001) can0 12345678#07\n"  // 29-bit id 0x12345678 is not 11-bit 0x678
      "(1.000001) can0 678#08\n");
  CandumpReader reader(in, "t.log");
  std::vector<int> kept;
  CandumpRecord r;
  while (reader.next(r)) kept.push_back(r.frame.data[0]);
  EXPECT_EQ(kept, (std::vector<int>{1, 2, 5, 6, 7, 8}));
  EXPECT_EQ(reader.time_not_increasing(), 2u);
  EXPECT_EQ(reader.records(), 6u);
  EXPECT_EQ(reader.malformed(), 0u);
  ASSERT_TRUE(reader.first_time_not_increasing());
  const std::string msg = reader.format_error(*reader.first_time_not_increasing());
  EXPECT_EQ(msg.substr(0, 8), "t.log:3:") << msg;
  EXPECT_NE(msg.find("line 1"), std::string::npos) << msg;  // the stamp it is not after
}

// A record its consumer refused (CRC, counter) is taken back: its stamp no longer sets its
// stream's clock, so the records after it that are later than the record before it are kept. A
// stream that keeps fewer records than it drops has broken time, said for the streams asked.
TEST(CandumpTime, ARefusedRecordIsTakenBackAndAMostlyDroppedStreamIsBroken) {
  std::istringstream in(
      "(1.000000) can0 110#01\n"
      "(9.000000) can0 110#02\n"  // far ahead, refused below
      "(1.010000) can0 110#03\n"
      "(1.020000) can0 110#04\n"
      "(5.000000) can0 111#05\n"  // far ahead, not refused: the rest of 111 is dropped
      "(1.010000) can0 111#06\n"
      "(1.020000) can0 111#07\n");
  CandumpReader reader(in, "t.log");
  std::vector<int> kept;
  CandumpRecord r;
  while (reader.next(r)) {
    kept.push_back(r.frame.data[0]);
    if (r.frame.data[0] == 2) reader.take_back(r);
  }
  EXPECT_EQ(kept, (std::vector<int>{1, 2, 3, 4, 5}));
  EXPECT_EQ(reader.time_not_increasing(), 2u);
  const auto all = [](const std::string&, const CanFrame&) { return true; };
  const std::string broken = reader.time_order_error(all);
  EXPECT_NE(broken.find("t.log: can0 111: 2 of 3 records dropped"), std::string::npos) << broken;
  // Asked only about 110, whose time is fine.
  EXPECT_EQ(
      reader.time_order_error([](const std::string&, const CanFrame& f) { return f.id == 0x110; }),
      "");
  // A stream's first record taken back: the next one starts it afresh.
  std::istringstream first("(9.000000) can0 110#01\n(1.000000) can0 110#02\n");
  CandumpReader again(first, "f.log");
  ASSERT_TRUE(again.next(r));
  again.take_back(r);
  ASSERT_TRUE(again.next(r));
  EXPECT_EQ(r.frame.data[0], 2);
  EXPECT_EQ(again.time_not_increasing(), 0u);
}

TEST(CandumpTime, AnOverlongLineEndsTheReadingWithBoundedMemory) {
  // /dev/zero as a log: no line end ever. The reader must stop at the bound, not buffer it all.
  std::string zeros(3 * CandumpReader::kMaxLineBytes, '\0');
  std::istringstream in("(1.000000) can0 110#01\n" + zeros + "\n(2.000000) can0 110#02\n");
  CandumpReader reader(in, "zero.log");
  CandumpRecord r;
  ASSERT_TRUE(reader.next(r));
  EXPECT_FALSE(reader.next(r));
  EXPECT_NE(reader.fatal_error().find("zero.log:2: line longer than 4096 bytes"), std::string::npos)
      << reader.fatal_error();
  // A line at the bound is still an ordinary (malformed) line.
  std::istringstream edge(std::string(CandumpReader::kMaxLineBytes, 'x') + "\n(1.0) can0 110#01\n");
  CandumpReader edge_reader(edge);
  EXPECT_TRUE(edge_reader.next(r));
  EXPECT_EQ(edge_reader.malformed(), 1u);
  EXPECT_EQ(edge_reader.fatal_error(), "");
}

TEST(CandumpTime, ReadWithALineBudgetReturnsBetweenMalformedLines) {
  std::string log;
  for (int i = 0; i < 100; ++i) log += "garbage\n";
  log += "(1.000000) can0 110#01\n";
  std::istringstream in(log);
  CandumpReader reader(in);
  CandumpRecord r;
  int budget_returns = 0;
  CandumpReadStatus s;
  while ((s = reader.read(r, 10)) == CandumpReadStatus::kBudget) ++budget_returns;
  EXPECT_EQ(s, CandumpReadStatus::kRecord);
  EXPECT_EQ(budget_returns, 10);
  EXPECT_EQ(reader.read(r, 10), CandumpReadStatus::kEnd);
}

TEST(CandumpTime, AFolderIsNotALog) {
  CandumpReader reader(::testing::TempDir());
  EXPECT_FALSE(reader.ok());
  EXPECT_NE(reader.open_error().find("is a folder"), std::string::npos) << reader.open_error();
}

TEST(CandumpWrite, InterfaceNamesThatWouldNotReadBackAreRefused) {
  std::stringstream ss;
  CandumpWriter w(ss);
  CanFrame f;
  f.id = 0x123;
  f.stamp_ns = 1'000'000'000;
  for (const char* bad : {"can 0", "a#b", "", "tab\there", "(x)", "sixteen_bytes_xx"}) {
    EXPECT_NE(candump_interface_error(bad), "") << bad;
    EXPECT_THROW(w.write(f, bad), std::invalid_argument) << bad;
  }
  EXPECT_EQ(ss.str(), "");
  EXPECT_EQ(candump_interface_error("vcan0"), "");
  f.stamp_ns = -1;
  EXPECT_THROW(w.write(f, "can0"), std::invalid_argument);
  f.stamp_ns = 1'000'000'000;
  w.write(f, "slcan_15_bytes_");
  CandumpReader reader(ss);
  CandumpRecord r;
  ASSERT_TRUE(reader.next(r));
  EXPECT_EQ(r.interface, "slcan_15_bytes_");
}
