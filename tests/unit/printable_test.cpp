// ecompass::printable: file text quoted in messages, safe for a terminal: control characters
// (C0, DEL, C1) and invalid UTF-8 escaped as \xNN, valid UTF-8 kept.
#include "ecompass/printable.hpp"

#include <gtest/gtest.h>

namespace {

TEST(Printable, ControlCharactersAndInvalidUtf8AreEscapedValidUtf8IsKept) {
  EXPECT_EQ(ecompass::printable("MAG_X in uT"), "MAG_X in uT");
  EXPECT_EQ(ecompass::printable("\x1b[31mRED\x1b[0m"), "\\x1B[31mRED\\x1B[0m");
  EXPECT_EQ(ecompass::printable("\x1b]0;pwned\x07"), "\\x1B]0;pwned\\x07");  // sets the title
  EXPECT_EQ(ecompass::printable("a\rb\nc\x7f"), "a\\x0Db\\x0Ac\\x7F");
  EXPECT_EQ(ecompass::printable("tab\tkept"), "tab\tkept");
  EXPECT_EQ(ecompass::printable("\xC2\xB5T m/s\xC2\xB2 \xCE\xBCT"),
            "\xC2\xB5T m/s\xC2\xB2 \xCE\xBCT");
  EXPECT_EQ(ecompass::printable("\xC2\x9B"
                                "2J"),
            "\\xC2\\x9B2J");                                 // C1 CSI in UTF-8
  EXPECT_EQ(ecompass::printable("\xB5T"), "\\xB5T");         // Windows-1252 micro: not UTF-8
  EXPECT_EQ(ecompass::printable("\xE2\x82"), "\\xE2\\x82");  // a cut sequence
  EXPECT_EQ(ecompass::printable("\xC0\xAF"), "\\xC0\\xAF");  // overlong '/'
  EXPECT_EQ(ecompass::printable("\xED\xA0\x80"), "\\xED\\xA0\\x80");       // a UTF-16 surrogate
  EXPECT_EQ(ecompass::printable("\xF0\x9F\x98\x80"), "\xF0\x9F\x98\x80");  // U+1F600 kept
  EXPECT_EQ(ecompass::printable(std::string("a\0b", 3)), "a\\x00b");
}

}  // namespace
