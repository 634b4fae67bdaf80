// Fuzz target: SampleDecoder with counter and CRC, on the reference module's classic and FD
// layouts. The input is a stream of frames; each takes 12 bytes of header then its data:
//   byte 0: which mapped message (or, with bit 7, a random id); byte 1: flags (bit 0 fix the CRC
//   so the frame passes the E2E check and reaches the counter and value logic, bit 1 FD variant
//   decoder, bit 2 remote, bit 3 error frame); byte 2: length; bytes 3..10: stamp step (signed);
//   byte 11: counter value written when the CRC is fixed.
// Invariants: every sample is finite, of a mapped sensor, stamped as its frame; the counters add
// up to the frames given.
#include <cstdint>
#include <cstring>
#include <vector>

#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/e2e.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"
#include "fuzz_common.hpp"

using namespace ecompass::transport;
using ecompass::fuzz::require;
using ecompass::fuzz::source_path;

namespace {

struct Variant {
  DbcDatabase dbc;
  Mapping mapping;
};

Variant load(const char* name) {
  const std::string base = std::string("deploy/can/ecompass_module_") + name;
  return {*load_dbc(source_path((base + ".dbc").c_str())),
          *load_mapping(source_path((base + ".yaml").c_str()))};
}

// Writes the mapped counter and a correct CRC into `f` for message `mm` of `v`.
void make_e2e_valid(const Variant& v, const MessageMapping& mm, std::uint8_t counter, CanFrame& f) {
  const DbcMessage* m = v.dbc.find_message(mm.message);
  if (mm.counter) insert_raw(*m->find_signal(mm.counter->signal), counter, f.data.data());
  if (mm.crc) {
    const DbcSignal* crc = m->find_signal(mm.crc->signal);
    const std::uint16_t id =
        mm.crc->data_id ? *mm.crc->data_id : static_cast<std::uint16_t>(m->id & 0xFFFF);
    f.data[crc->first_byte()] = compute_e2e_crc(id, f.data.data(), m->size, crc->first_byte());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Variant variants[2] = {load("classic"), load("fd")};
  SampleDecoder decoders[2] = {*SampleDecoder::create(variants[0].dbc, variants[0].mapping),
                               *SampleDecoder::create(variants[1].dbc, variants[1].mapping)};
  std::uint64_t given[2] = {0, 0};
  std::int64_t stamp = 1'700'000'000'000'000'000;
  std::vector<SensorSample> out;
  std::size_t pos = 0;
  while (pos + 12 <= size) {
    const std::uint8_t* h = data + pos;
    const int which = (h[1] >> 1) & 1;
    const Variant& v = variants[which];
    CanFrame f;
    const auto& mm = v.mapping.messages[h[0] % v.mapping.messages.size()];
    const DbcMessage* m = v.dbc.find_message(mm.message);
    f.id = (h[0] & 0x80) ? (static_cast<std::uint32_t>(h[0]) << 3 | h[2]) & kMaxStandardId : m->id;
    f.extended = (h[0] & 0x80) ? false : m->extended;
    f.fd = m->fd;
    f.remote = (h[1] & 4) != 0;
    f.error = (h[1] & 8) != 0;
    f.len = static_cast<std::uint8_t>(h[2] % 65);
    std::int64_t step;
    std::memcpy(&step, h + 3, sizeof step);
    stamp += step % 1'000'000'000;  // may go backwards: the decoder does not assume order
    f.stamp_ns = stamp;
    pos += 12;
    const std::size_t n = std::min<std::size_t>(f.len, size - pos);
    std::memcpy(f.data.data(), data + pos, n);
    pos += n;
    if (h[1] & 1) make_e2e_valid(v, mm, h[11], f);
    out.clear();
    decoders[which].decode(f, out);
    ++given[which];
    for (const auto& s : out) {
      require(s.value.allFinite(), "samples are finite");
      require(s.stamp_ns == f.stamp_ns, "a sample carries its frame's stamp");
      require(s.sensor_id == v.mapping.sensor_id, "a sample of the mapped module");
    }
  }
  for (int k = 0; k < 2; ++k) {
    const DecoderCounters c = decoders[k].counters();
    require(c.frames == given[k], "every frame counted");
    require(c.frames ==
                c.frames_decoded + c.unknown_id + c.non_data + c.rejected() + c.frames_non_finite,
            "each frame has exactly one verdict");
  }
  return 0;
}
