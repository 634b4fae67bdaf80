// DBC reader and signal codec: layouts computed by hand from the DBC bit-numbering rules.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"

using namespace ecompass::transport;

namespace {

const std::string kTestDbc = std::string(ECOMPASS_TEST_DATA) + "/transport/codec_test.dbc";

DbcDatabase load_test_db() {
  auto r = load_dbc(kTestDbc);
  if (!r) throw std::runtime_error(r.error());
  return *r;
}

DbcSignal sig(unsigned start, unsigned len, ByteOrder order, bool is_signed) {
  DbcSignal s;
  s.start_bit = start;
  s.length = len;
  s.byte_order = order;
  s.is_signed = is_signed;
  return s;
}

const DbcParseOptions kStrict{true};

std::string wrap(const std::string& body) {
  return "VERSION \"\"\nNS_ :\n\tCM_\nBS_:\nBU_: A\n" + body;
}

}  // namespace

TEST(Dbc, ParsesMessagesSignalsAndTolerates) {
  const DbcDatabase db = load_test_db();
  ASSERT_EQ(db.messages.size(), 5u);
  const DbcMessage* m = db.find_message("INTEL_MIX");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->id, 100u);
  EXPECT_FALSE(m->extended);
  EXPECT_EQ(m->size, 8u);
  EXPECT_EQ(m->transmitter, "IMU");
  EXPECT_EQ(m->comment, "Intel signals of odd lengths and offsets.");
  const DbcSignal* u12 = m->find_signal("U12");
  ASSERT_NE(u12, nullptr);
  EXPECT_EQ(u12->start_bit, 0u);
  EXPECT_EQ(u12->length, 12u);
  EXPECT_EQ(u12->byte_order, ByteOrder::kIntel);
  EXPECT_FALSE(u12->is_signed);
  EXPECT_DOUBLE_EQ(u12->factor, 0.5);
  EXPECT_DOUBLE_EQ(u12->offset, -10);
  EXPECT_DOUBLE_EQ(u12->minimum, -10);
  EXPECT_DOUBLE_EQ(u12->maximum, 2037.5);
  EXPECT_EQ(u12->unit, "unit_a");
  ASSERT_EQ(u12->receivers.size(), 1u);
  EXPECT_EQ(u12->receivers[0], "GW");
  EXPECT_NE(db.comment.find("spans\nthree lines and has a \"quote\"."), std::string::npos)
      << db.comment;
  EXPECT_EQ(db.find_message("MOTO_MIX")->find_signal("M16")->comment, "Motorola signed 16-bit.");
  EXPECT_EQ(db.value_tables.at("Modes").at(2), "Fast");
  EXPECT_EQ(db.find_message("MUXED")->find_signal("MUX")->value_descriptions.at(1),
            "PressureHumidity");
}

TEST(Dbc, ExtendedIdsUseBit31) {
  const DbcDatabase db = load_test_db();
  const DbcMessage* m = db.find_message("EXT_ID");
  ASSERT_NE(m, nullptr);
  EXPECT_TRUE(m->extended);
  EXPECT_EQ(m->id, 2147484320u - 0x80000000u);
  EXPECT_EQ(db.find_message(0x18FEC110u, true)->name, "EXT_BIG");
  EXPECT_EQ(db.find_message(0x2A0u, false), nullptr);  // same number, not a standard id
  EXPECT_EQ(m->find_signal("EXT_FLOAT")->value_type, SignalValueType::kFloat32);
}

TEST(Dbc, IntelLayoutByHand) {
  // 12 bits from bit 4: low nibble of byte 0 is not part of it; bits 4..7 of byte 0 are the low
  // nibble of the value, byte 1 the high byte.
  std::array<std::uint8_t, 8> d{};
  const DbcSignal s = sig(4, 12, ByteOrder::kIntel, false);
  insert_raw(s, 0xABC, d.data());
  EXPECT_EQ(d[0], 0xC0);
  EXPECT_EQ(d[1], 0xAB);
  EXPECT_EQ(extract_raw(s, d.data()), 0xABCu);
  // Other bits untouched.
  d[0] |= 0x0F;
  insert_raw(s, 0x123, d.data());
  EXPECT_EQ(d[0], 0x3F);
  EXPECT_EQ(d[1], 0x12);
}

TEST(Dbc, MotorolaLayoutByHand) {
  // Motorola 16-bit at start bit 7 (MSB of byte 0): byte 0 high, byte 1 low (big endian).
  std::array<std::uint8_t, 8> d{};
  const DbcSignal s = sig(7, 16, ByteOrder::kMotorola, false);
  insert_raw(s, 0x1234, d.data());
  EXPECT_EQ(d[0], 0x12);
  EXPECT_EQ(d[1], 0x34);
  // 12 bits at start bit 23 (MSB of byte 2): byte 2 all 8 high bits, then the high nibble of
  // byte 3 for the 4 low bits.
  std::array<std::uint8_t, 8> e{};
  const DbcSignal t = sig(23, 12, ByteOrder::kMotorola, false);
  insert_raw(t, 0xABC, e.data());
  EXPECT_EQ(e[2], 0xAB);
  EXPECT_EQ(e[3], 0xC0);
  EXPECT_EQ(extract_raw(t, e.data()), 0xABCu);
  // 4 bits at start bit 27 (bit 3 of byte 3): the low nibble of byte 3.
  const DbcSignal u = sig(27, 4, ByteOrder::kMotorola, false);
  insert_raw(u, 0x5, e.data());
  EXPECT_EQ(e[3], 0xC5);
  EXPECT_EQ(extract_raw(t, e.data()), 0xABCu);
}

TEST(Dbc, SignedValuesSignExtend) {
  std::array<std::uint8_t, 8> d{};
  DbcSignal s = sig(12, 12, ByteOrder::kIntel, true);
  s.factor = 0.25;
  encode_signal(s, -3.25, d.data());
  EXPECT_EQ(static_cast<std::int64_t>(extract_raw(s, d.data())), -13);
  EXPECT_DOUBLE_EQ(*decode_signal(s, d.data(), 8), -3.25);
  DbcSignal m = sig(7, 16, ByteOrder::kMotorola, true);
  m.factor = 0.01;
  encode_signal(m, -204.31, d.data());
  EXPECT_NEAR(*decode_signal(m, d.data(), 8), -204.31, 1e-9);
  // Saturation at the raw range instead of wrapping.
  encode_signal(m, 1e6, d.data());
  EXPECT_NEAR(*decode_signal(m, d.data(), 8), 327.67, 1e-9);
  encode_signal(m, -1e6, d.data());
  EXPECT_NEAR(*decode_signal(m, d.data(), 8), -327.68, 1e-9);
}

TEST(Dbc, RandomRoundTripEverySignalOfTheTestDatabase) {
  const DbcDatabase db = load_test_db();
  std::mt19937_64 rng(42);
  for (const auto& m : db.messages) {
    for (int rep = 0; rep < 200; ++rep) {
      std::map<std::string, double> values;
      std::optional<std::uint64_t> mux;
      if (const DbcSignal* ms = m.multiplexor()) {
        mux = rng() % 2;
        values[ms->name] = static_cast<double>(*mux);
      }
      for (const auto& s : m.signals) {
        if (s.is_multiplexor || (s.multiplex_value && *s.multiplex_value != *mux)) continue;
        if (s.value_type == SignalValueType::kFloat32) {
          values[s.name] = static_cast<double>(
              static_cast<float>(std::uniform_real_distribution<>(-1e3, 1e3)(rng)));
          continue;
        }
        const std::uint64_t mask = s.length >= 64 ? ~0ull : ((1ull << s.length) - 1);
        std::uint64_t raw = rng() & mask;
        if (s.is_signed && s.length < 64 && (raw >> (s.length - 1)) & 1) raw |= ~mask;
        values[s.name] = raw_to_physical(s, raw);
      }
      const CanFrame f = encode_message(m, values);
      const auto back = decode_message(m, f);
      for (const auto& [name, v] : values) {
        ASSERT_TRUE(back.count(name)) << m.name << "." << name;
        EXPECT_NEAR(back.at(name), v, 1e-9 * std::max(1.0, std::abs(v))) << m.name << "." << name;
      }
      for (const auto& [name, v] : back)
        EXPECT_TRUE(values.count(name)) << "decoded extra " << name;
    }
  }
}

TEST(Dbc, MultiplexedSignalsDecodeOnlyForTheirValue) {
  const DbcDatabase db = load_test_db();
  const DbcMessage& m = *db.find_message("MUXED");
  CanFrame f = encode_message(m, {{"MUX", 1}, {"PRESS", 1013.2}, {"HUMID", 45.5}, {"ALWAYS", 7}});
  auto v = decode_message(m, f);
  EXPECT_EQ(v.count("TEMP"), 0u);
  EXPECT_NEAR(v.at("PRESS"), 1013.2, 1e-9);
  EXPECT_NEAR(v.at("HUMID"), 45.5, 1e-9);
  EXPECT_EQ(v.at("ALWAYS"), 7);
  f = encode_message(m, {{"MUX", 0}, {"TEMP", -12.34}, {"PRESS", 99}});
  v = decode_message(m, f);
  EXPECT_NEAR(v.at("TEMP"), -12.34, 1e-9);
  EXPECT_EQ(v.count("PRESS"), 0u);  // not selected: not written, not decoded
  EXPECT_THROW(encode_message(m, {{"NOPE", 1}}), std::invalid_argument);
}

TEST(Dbc, ShortFrameLeavesSignalsOut) {
  const DbcDatabase db = load_test_db();
  const DbcMessage& m = *db.find_message("INTEL_MIX");
  CanFrame f = encode_message(m, {{"U12", 100}, {"U19", 5}});
  f.len = 3;
  const auto v = decode_message(m, f);
  EXPECT_EQ(v.count("U12"), 1u);
  EXPECT_EQ(v.count("U19"), 0u);
  EXPECT_FALSE(decode_signal(*m.find_signal("U19"), f.data.data(), f.len));
}

TEST(Dbc, MalformedFilesNameTheLine) {
  struct Case {
    std::string text;
    int line;
    std::string words;
  };
  const std::vector<Case> cases = {
      {wrap("BO_ x NAME: 8 A\n"), 6, "message id"},
      {wrap("BO_ 100 NAME: 8 A\n SG_ S : 0|8@2+ (1,0) [0|0] \"\" A\n"), 7, "byte order"},
      {wrap("BO_ 100 NAME: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\n SG_ T : 60|8@1+ (1,0) [0|0] "
            "\"\" A\n"),
       8, "does not fit"},
      {wrap(" SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\n"), 6, "outside a BO_"},
      {wrap("BO_ 100 NAME: 8 A\n SG_ S : 0|8@1+ (1,0 [0|0] \"\" A\n"), 7, "')'"},
      {wrap("BO_ 100 NAME: 8 A\n SG_ S : 0|0@1+ (1,0) [0|0] \"\" A\n"), 7, "length"},
      {wrap("BO_ 100 NAME: 8 A\n SG_ S m1 : 0|8@1+ (1,0) [0|0] \"\" A\n"), 7, "no multiplexor"},
      {wrap("BO_ 100 NAME: 8 A\nBO_ 100 OTHER: 8 A\n"), 7, "duplicate message id"},
      {wrap("BO_ 4000 NAME: 8 A\n"), 6, "exceeds 2047"},
      {wrap("BO_ 100 NAME: 9 A\n"), 6, "not a CAN or CAN FD length"},
      {wrap("CM_ \"never closed;\n"), 6, "not terminated"},
      {wrap("this is not dbc\n"), 6, "unexpected text"},
      {wrap("BO_ 100 NAME: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\nSIG_VALTYPE_ 100 S : 1;\n"), 8,
       "32 (float)"},
  };
  for (const auto& c : cases) {
    auto r = parse_dbc(c.text, "t.dbc", kStrict);
    ASSERT_FALSE(r) << c.text;
    EXPECT_NE(r.error().find("t.dbc:" + std::to_string(c.line) + ":"), std::string::npos)
        << "want line " << c.line << ", got: " << r.error();
    EXPECT_NE(r.error().find(c.words), std::string::npos)
        << "want '" << c.words << "', got: " << r.error();
  }
  EXPECT_NE(load_dbc("/nonexistent/x.dbc").error().find("cannot open"), std::string::npos);
  EXPECT_NE(load_dbc(::testing::TempDir()).error().find("is a folder, not a DBC file"),
            std::string::npos);
  // A device is refused before it is read: /dev/zero grew the process by 250 MB/s until the
  // kernel killed it. The mapping's loader is bounded the same way.
  EXPECT_NE(load_dbc("/dev/zero").error().find("/dev/zero: not a regular file"), std::string::npos);
  EXPECT_NE(load_mapping("/dev/zero").error().find("mapping file /dev/zero: not a regular file"),
            std::string::npos);
}

TEST(Dbc, ReferenceModuleDbcsParse) {
  for (const char* f : {"ecompass_module_classic.dbc", "ecompass_module_fd.dbc"}) {
    auto r = load_dbc(std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/" + f);
    ASSERT_TRUE(r) << r.error();
  }
  auto fd = load_dbc(std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/ecompass_module_fd.dbc");
  const DbcMessage& m = fd->messages.at(0);
  EXPECT_EQ(m.size, 64u);
  EXPECT_TRUE(m.extended);
  EXPECT_EQ(m.id, 0x18FEC110u);
}

namespace {
std::string test_dbc_text() {
  std::ifstream in(kTestDbc);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// `base` with 1..4 random deletions, insertions or replacements of DBC punctuation.
std::string mutate(std::string text, std::mt19937& rng) {
  const std::string alphabet = " \t\n\r:|@+-()[],;\"0123456789ABM_mx.";
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    const std::size_t pos = rng() % text.size();
    switch (rng() % 3) {
      case 0:
        text.erase(pos, 1 + rng() % 5);
        break;
      case 1:
        text.insert(pos, 1, alphabet[rng() % alphabet.size()]);
        break;
      default:
        text[pos] = alphabet[rng() % alphabet.size()];
    }
  }
  return text;
}
}  // namespace

TEST(Dbc, MutatedFilesGiveAResultOrALineNeverACrash) {
  const std::string base = test_dbc_text();
  std::mt19937 rng(77);
  int errors = 0;
  for (int i = 0; i < 2000; ++i) {
    const std::string text = mutate(base, rng);
    const auto r = parse_dbc(text, "m.dbc", kStrict);
    if (!r) {
      ++errors;
      EXPECT_EQ(r.error().rfind("m.dbc:", 0), 0u) << r.error();
    }
  }
  EXPECT_GT(errors, 100);  // the mutations do break files, and each break is reported
}

// ---- real vehicle DBC files: tolerant loading
// ------------------------------------------------------

namespace {
const char* kTwoMessages =
    "BO_ 100 USED: 8 A\n"
    " SG_ X : 0|16@1- (0.1,0) [-3276.8|3276.7] \"uT\" A\n"
    " SG_ Y : 16|16@1- (0.1,0) [-3276.8|3276.7] \"uT\" A\n"
    "BO_ 200 OTHER: 8 A\n"
    " SG_ Z : 0|8@1+ (1,0) [0|255] \"\" A\n";
}

TEST(DbcTolerant, AMalformedStatementIsSkippedNamedAndCounted) {
  // As in real vehicle DBCs: a CM_ SG_ without signal name, a VAL_ missing its ';', a stray line.
  const std::string text = wrap(std::string(kTwoMessages) +
                                "CM_ SG_ 200 \"no signal name\";\n"  // line 11
                                "VAL_ 200 Z 0 \"off\" 1 \"on\"\n"    // line 12: no ';'
                                "VAL_ 100 X 0 \"zero\" ;\n"          // line 13: still read
                                "CM_ BO_ 100 \"kept\";\n");
  auto strict = parse_dbc(text, "car.dbc", kStrict);
  ASSERT_FALSE(strict);
  EXPECT_NE(strict.error().find("car.dbc:11:"), std::string::npos) << strict.error();

  auto r = parse_dbc(text, "car.dbc");
  ASSERT_TRUE(r) << r.error();
  const DbcDatabase& db = *r;
  ASSERT_EQ(db.skipped.size(), 2u);
  EXPECT_EQ(db.describe(db.skipped[0]).rfind("car.dbc:11: skipped CM_: expected signal name", 0),
            0u)
      << db.describe(db.skipped[0]);
  EXPECT_EQ(db.skipped[1].line, 12);
  EXPECT_NE(db.skipped[1].reason.find(
                "missing ';' at the end of VAL_ (line 13 starts the next statement)"),
            std::string::npos)
      << db.skipped[1].reason;
  EXPECT_EQ(db.find_message("USED")->find_signal("X")->value_descriptions.at(0), "zero");
  EXPECT_EQ(db.find_message("USED")->comment, "kept");
}

TEST(DbcTolerant, ABrokenMessageOrSignalIsSkippedWithItsLine) {
  const std::string text = wrap(std::string(kTwoMessages) +
                                "BO_ 300 BROKEN: 99 A\n"  // line 11
                                " SG_ LOST : 0|8@1+ (1,0) [0|255] \"\" A\n"
                                "BO_ 400 HALF: 8 A\n"
                                " SG_ GOOD : 0|8@1+ (1,0) [0|255] \"\" A\n"
                                " SG_ BAD : 8|8@7+ (1,0) [0|255] \"\" A\n");  // line 15
  auto r = parse_dbc(text, "car.dbc");
  ASSERT_TRUE(r) << r.error();
  const DbcDatabase& db = *r;
  EXPECT_EQ(db.find_message("BROKEN"), nullptr);
  ASSERT_NE(db.find_message("HALF"), nullptr);
  EXPECT_NE(db.find_message("HALF")->find_signal("GOOD"), nullptr);
  EXPECT_EQ(db.find_message("HALF")->find_signal("BAD"), nullptr);
  ASSERT_EQ(db.skipped.size(), 2u);
  EXPECT_EQ(db.describe(db.skipped[0]),
            "car.dbc:11: skipped BO_ BROKEN with its 1 signal(s): message size 99 is not a CAN or "
            "CAN FD length");
  EXPECT_EQ(db.describe(db.skipped[1])
                .rfind("car.dbc:15: skipped SG_ BAD of message HALF: byte order", 0),
            0u)
      << db.describe(db.skipped[1]);
}

TEST(DbcTolerant, AByteOrderMarkAndCrOnlyLineEndsAreRead) {
  std::string text = "\xEF\xBB\xBF" + wrap(kTwoMessages);
  for (char& c : text)
    if (c == '\n') c = '\r';
  auto r = parse_dbc(text, "mac.dbc", kStrict);
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->messages.size(), 2u);
  ASSERT_NE(r->find_message("OTHER"), nullptr);
  EXPECT_EQ(r->find_message("OTHER")->line, 9);
  // CR LF too.
  std::string crlf;
  for (char c : wrap(kTwoMessages)) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  auto w = parse_dbc(crlf, "win.dbc", kStrict);
  ASSERT_TRUE(w) << w.error();
  EXPECT_EQ(w->find_message("OTHER")->line, 9);
}

TEST(DbcIds, Bits29And30WithoutBit31AreRefusedNotReadAsAStandardId) {
  // 1073742337 = 0x40000201: it used to load silently as standard id 0x201.
  auto r = parse_dbc(wrap("BO_ 1073742337 ODD: 8 A\n"), "ids.dbc", kStrict);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("ids.dbc:6: message id 1073742337 (0x40000201) has bit 29 or 30 set"),
            std::string::npos)
      << r.error();
  auto e = parse_dbc(wrap("BO_ 3758096897 ODD: 8 A\n"), "ids.dbc", kStrict);  // 0xE0000201
  EXPECT_FALSE(e);
  auto t = parse_dbc(wrap("BO_ 1073742337 ODD: 8 A\n"), "ids.dbc");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->find_message(0x201, false), nullptr);
  ASSERT_EQ(t->skipped.size(), 1u);
  EXPECT_EQ(t->skipped[0].message, "ODD");
}

TEST(DbcIds, IndependentSignalsMessageWithoutBit31IsAccepted) {
  for (const char* id : {"3221225472", "1073741824"}) {  // 0xC0000000, 0x40000000
    auto r = parse_dbc(wrap(std::string("BO_ ") + id +
                            " VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n"
                            " SG_ FREE : 0|16@1+ (1,0) [0|0] \"\" Vector__XXX\n" +
                            kTwoMessages),
                       "i.dbc", kStrict);
    ASSERT_TRUE(r) << id << ": " << r.error();
    EXPECT_EQ(r->messages.size(), 2u);
    EXPECT_EQ(r->find_message("VECTOR__INDEPENDENT_SIG_MSG"), nullptr);
  }
}

TEST(DbcFrameFormat, VFrameFormatDeclaresCanFdMessagesOfEightBytesOrLess) {
  const std::string text =
      wrap(std::string(kTwoMessages) +
           "BA_DEF_ BO_ \"VFrameFormat\" ENUM \"StandardCAN\",\"ExtendedCAN\",\"reserved\","
           "\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\","
           "\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\","
           "\"StandardCAN_FD\",\"ExtendedCAN_FD\";\n"
           "BA_DEF_DEF_ \"VFrameFormat\" \"StandardCAN\";\n"
           "BA_ \"VFrameFormat\" BO_ 100 14;\n");
  auto r = parse_dbc(text, "fd.dbc", kStrict);
  ASSERT_TRUE(r) << r.error();
  EXPECT_TRUE(r->find_message("USED")->fd);
  EXPECT_FALSE(r->find_message("OTHER")->fd);
  const CanFrame f = encode_message(*r->find_message("USED"), {{"X", 1.0}});
  EXPECT_TRUE(f.fd);
  EXPECT_EQ(f.len, 8);
  EXPECT_FALSE(encode_message(*r->find_message("OTHER"), {}).fd);
  // Without a BA_DEF_, Vector's enum: 15 = ExtendedCAN_FD. An index outside the enum is an error.
  auto v = parse_dbc(wrap(std::string(kTwoMessages) + "BA_ \"VFrameFormat\" BO_ 200 15;\n"),
                     "v.dbc", kStrict);
  ASSERT_TRUE(v) << v.error();
  EXPECT_TRUE(v->find_message("OTHER")->fd);
  auto bad = parse_dbc(wrap(std::string(kTwoMessages) + "BA_ \"VFrameFormat\" BO_ 200 42;\n"),
                       "v.dbc", kStrict);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("v.dbc:11: VFrameFormat 42 of message OTHER"), std::string::npos)
      << bad.error();
}

TEST(DbcValidation, SignalsThatCannotDecodeCorrectlyAreRefused) {
  struct Case {
    std::string signals;
    std::string words;
  };
  const std::vector<Case> cases = {
      {" SG_ A : 0|16@1+ (1,0) [0|0] \"\" X\n SG_ B : 8|8@1+ (1,0) [0|0] \"\" X\n",
       "B overlaps signal A (line 7)"},
      {" SG_ A : 7|16@0+ (1,0) [0|0] \"\" X\n SG_ B : 15|4@0+ (1,0) [0|0] \"\" X\n",
       "B overlaps signal A"},
      {" SG_ A : 0|8@1+ (1,0) [10|5] \"\" X\n", "minimum 10.000000 > maximum 5.000000"},
      {" SG_ A : 0|16@1+ (1e308,0) [0|0] \"\" X\n", "overflow a double"},
      {" SG_ A : 0|8@1- (1,-1.7e308) [0|0] \"\" X\n SG_ B : 8|8@1+ (1e306,0) [0|0] \"\" X\n",
       "overflow"},
  };
  for (const auto& c : cases) {
    const std::string text = wrap("BO_ 100 M: 8 A\n" + c.signals);
    auto strict = parse_dbc(text, "v.dbc", kStrict);
    ASSERT_FALSE(strict) << c.signals;
    EXPECT_NE(strict.error().find(c.words), std::string::npos) << strict.error();
    auto tolerant = parse_dbc(text, "v.dbc");
    ASSERT_TRUE(tolerant) << tolerant.error();
    ASSERT_FALSE(tolerant->skipped.empty());
    EXPECT_NE(tolerant->skipped[0].reason.find(c.words), std::string::npos);
  }
  // Multiplexed signals of different groups may share bits; a signal outside the groups may not.
  const std::string mux = wrap(
      "BO_ 100 M: 8 A\n SG_ SEL M : 0|8@1+ (1,0) [0|0] \"\" X\n"
      " SG_ P m0 : 8|16@1+ (1,0) [0|0] \"\" X\n SG_ Q m1 : 8|16@1+ (1,0) [0|0] \"\" X\n");
  EXPECT_TRUE(parse_dbc(mux, "m.dbc", kStrict));
  auto clash = parse_dbc(mux + " SG_ R : 16|8@1+ (1,0) [0|0] \"\" X\n", "m.dbc", kStrict);
  EXPECT_FALSE(clash);
}

TEST(DbcTolerant, MutatedFilesLoadWithEverySkipNamingALine) {
  const std::string base = test_dbc_text();
  std::mt19937 rng(78);
  int with_skips = 0;
  for (int i = 0; i < 2000; ++i) {
    const std::string text = mutate(base, rng);
    const auto r = parse_dbc(text, "m.dbc");
    ASSERT_TRUE(r) << r.error();  // tolerant loading always yields a database
    for (const auto& sk : r->skipped) {
      EXPECT_GE(sk.line, 1);
      EXPECT_FALSE(sk.reason.empty());
    }
    with_skips += r->skipped.empty() ? 0 : 1;
  }
  EXPECT_GT(with_skips, 100);
}

// Regression (fuzz_dbc finding): a NUL byte among a signal's receivers made the receiver loop
// spin forever (strchr finds the terminator, so NUL counted as a stop character).
TEST(DbcFuzzFindings, ANulByteInAReceiverListEndsTheStatement) {
  std::string text = wrap("BO_ 100 M: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" RECEIVER");
  text += std::string(3, '\0') + " OTHER\n";
  const auto r = parse_dbc(text, "nul.dbc", kStrict);  // returns (it used to hang)
  ASSERT_TRUE(r) << r.error();
  ASSERT_NE(r->find_message("M"), nullptr);
  EXPECT_EQ(r->find_message("M")->find_signal("S")->receivers.size(), 2u);
}
