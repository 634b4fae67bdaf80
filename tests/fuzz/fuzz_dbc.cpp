// Fuzz target: the DBC reader, strict and tolerant, and the codec over what it loaded.
// Invariants: strict gives a database or an error naming source:line; tolerant always gives a
// database; every skipped statement has a line and a reason; decoding any frame of any loaded
// message never reads outside the frame, and encoding what was decoded gives a frame of the
// message's size.
#include <cstdint>
#include <string_view>

#include "ecompass/transport/dbc.hpp"
#include "fuzz_common.hpp"

using namespace ecompass::transport;
using ecompass::fuzz::require;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const DbcParseResult strict = parse_dbc(text, "f.dbc", DbcParseOptions{true});
  require(strict || strict.error().rfind("f.dbc:", 0) == 0, "strict error names source:line");
  const DbcParseResult tolerant = parse_dbc(text, "f.dbc");
  require(tolerant.has_value(), "tolerant loading always yields a database");
  for (const auto& sk : tolerant->skipped)
    require(sk.line >= 1 && !sk.reason.empty(), "a skipped statement has a line and a reason");
  CanFrame frame;
  frame.len = 64;
  for (std::size_t i = 0; i < 64; ++i)
    frame.data[i] = static_cast<std::uint8_t>(size > 0 ? data[i % size] : 0);
  std::size_t messages = 0;
  for (const auto& m : tolerant->messages) {
    if (++messages > 64) break;
    const auto values = decode_message(m, frame);
    const CanFrame again = encode_message(m, values);
    require(again.len == m.size, "an encoded frame has the message's size");
  }
  return 0;
}
