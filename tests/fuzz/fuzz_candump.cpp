// Fuzz target: the candump log reader. Invariants: every record read has a valid stamp and a
// frame the format allows; stamps strictly increase per stream (interface + id); a record whose
// interface can be written formats to a line that parses back to the same frame (stamps in whole
// microseconds, as candump writes them); lines_read counts every line.
#include <cstdint>
#include <map>
#include <sstream>
#include <string>
#include <tuple>

#include "ecompass/transport/candump.hpp"
#include "fuzz_common.hpp"

using namespace ecompass::transport;
using ecompass::fuzz::require;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  CandumpReader reader(in, "f.log");
  CandumpRecord rec;
  std::map<std::tuple<std::string, std::uint32_t, bool, bool>, std::int64_t> last;
  std::size_t records = 0;
  for (;;) {
    const CandumpReadStatus s = reader.read(rec, 7);
    if (s == CandumpReadStatus::kEnd) break;
    if (s == CandumpReadStatus::kBudget) continue;
    ++records;
    const CanFrame& f = rec.frame;
    require(is_valid_stamp(f.stamp_ns), "stamp in the valid range");
    require(f.fd ? is_valid_fd_length(f.len) : f.len <= 8, "length the frame kind allows");
    require(f.extended ? f.id <= kMaxExtendedId : (f.error || f.id <= kMaxStandardId),
            "id in range");
    const auto key = std::make_tuple(rec.interface, f.id, f.extended, f.error);
    auto it = last.find(key);
    require(it == last.end() || f.stamp_ns > it->second, "stamps strictly increase per stream");
    last[key] = f.stamp_ns;
    if (candump_interface_error(rec.interface).empty()) {
      const auto parsed = parse_candump_line(format_candump_line(f, rec.interface));
      require(parsed.has_value(), "written line parses");
      const CandumpRecord& back = *parsed;
      CanFrame expect = f;
      expect.stamp_ns = f.stamp_ns / 1000 * 1000;
      require(back.frame == expect, "written line reads back the same frame");
      require(back.interface == rec.interface, "interface reads back");
    }
  }
  require(records == reader.records(), "records counted");
  require(reader.fatal_error().empty() || reader.fatal_error().rfind("f.log:", 0) == 0,
          "fatal error names the line");
  return 0;
}
