// Fuzz target: the mapping YAML. Invariants: a mapping or an error naming the source; a loaded
// mapping has at least one module, finite rotation matrices, a sensor_id of every sensor among its
// modules; compiling it against the reference DBCs gives a decoder or an error, never a crash.
#include <cmath>
#include <cstdint>
#include <string_view>

#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"
#include "fuzz_common.hpp"

using namespace ecompass::transport;
using ecompass::fuzz::require;
using ecompass::fuzz::source_path;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const DbcDatabase classic =
      *load_dbc(source_path("deploy/can/ecompass_module_classic.dbc"));
  static const DbcDatabase fd = *load_dbc(source_path("deploy/can/ecompass_module_fd.dbc"));
  const MappingLoadResult r =
      parse_mapping(std::string_view(reinterpret_cast<const char*>(data), size), "f.yaml");
  if (!r) {
    require(r.error().rfind("f.yaml: ", 0) == 0, "an error names the source");
    return 0;
  }
  const Mapping& m = *r;
  require(!m.modules.empty() && !m.messages.empty(), "a mapping has modules and messages");
  for (const auto& mm : m.messages)
    for (const auto& sm : mm.sensors) {
      require(m.find_module(sm.sensor_id) != nullptr, "every sensor's id is a module");
      require(sm.mounting.allFinite() && std::isfinite(sm.scale_to_si),
              "finite mounting and scale");
    }
  for (const DbcDatabase* db : {&classic, &fd}) {
    auto d = SampleDecoder::create(*db, m);
    require(d.has_value() != !d.error().empty(), "a decoder or an error");
  }
  return 0;
}
