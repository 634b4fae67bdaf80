#include "ecompass/transport/sample_decoder.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ecompass/printable.hpp"

namespace ecompass::transport {

const char* to_string(FrameVerdict v) {
  switch (v) {
    case FrameVerdict::kDecoded:
      return "decoded";
    case FrameVerdict::kUnknownId:
      return "unknown id";
    case FrameVerdict::kNonData:
      return "remote or error frame";
    case FrameVerdict::kDlcTooShort:
      return "DLC too short";
    case FrameVerdict::kCrcError:
      return "CRC error";
    case FrameVerdict::kCounterRepeated:
      return "counter repeated";
    case FrameVerdict::kCounterStale:
      return "counter stale";
    case FrameVerdict::kNonFinite:
      return "no finite sample";
  }
  return "?";
}

namespace detail {

struct CompiledSensor {
  SensorKind kind;
  std::uint32_t sensor_id;
  std::array<DbcSignal, 3> axes;
  Eigen::Matrix3d to_body_si;  // mounting * scale_to_si
  Eigen::Matrix3d mounting;
  double scale_to_si;
  std::uint32_t sequence = 0;
  std::optional<DbcSignal> saturated;  // the sensor's status signal, when mapped
  std::optional<std::uint32_t> saturated_equals, saturated_mask;
};

struct CompiledMessage {
  std::string name;
  std::uint32_t id = 0;
  bool extended = false;
  bool fd = false;  // sent as CAN FD (DbcMessage::fd)
  unsigned size = 0;
  std::vector<CompiledSensor> sensors;
  std::vector<DbcSignal> other_signals;  // unmapped signals (encoder writes them as 0 raw)
  std::optional<DbcSignal> counter;
  AliveCounterChecker checker;
  std::optional<DbcSignal> crc;
  unsigned crc_byte = 0;
  std::uint16_t data_id = 0;
  bool seen = false;               // decoder: a frame of this message was accepted before
  std::uint64_t next_counter = 0;  // encoder
};

}  // namespace detail

namespace {

std::uint32_t key_of(std::uint32_t id, bool extended) {
  return id | (extended ? 0x80000000u : 0u);
}

// The signal names a message mapping uses (axes, counter, CRC).
std::vector<std::string> used_signals(const MessageMapping& mm) {
  std::vector<std::string> used;
  for (const auto& sm : mm.sensors) used.insert(used.end(), sm.axes.begin(), sm.axes.end());
  if (mm.counter) used.push_back(mm.counter->signal);
  if (mm.crc) used.push_back(mm.crc->signal);
  for (const auto& sm : mm.sensors)
    if (sm.saturated) used.push_back(sm.saturated->signal);
  return used;
}

// A statement a tolerant DBC load skipped that the mapped message depends on: the message itself
// (or its whole definition in doubt) or a signal it uses: refused, naming the statement.
Expected<void> check_no_skipped_dependency(const DbcDatabase& dbc, const MessageMapping& mm,
                                           const std::string& where) {
  const auto used = used_signals(mm);
  for (const auto& sk : dbc.skipped) {
    if (sk.message != mm.message) continue;
    bool hit = sk.keyword == "BO_" || sk.signals.empty();
    for (const auto& name : sk.signals)
      hit = hit || std::find(used.begin(), used.end(), name) != used.end();
    if (hit)
      return Unexpected(where + ": uses what the DBC loader had to skip: " + dbc.describe(sk));
  }
  return {};
}

// A signal of message `m` by name, usable as a plain (not multiplexed) value.
Expected<const DbcSignal*> plain_signal(const DbcMessage& m, const std::string& name,
                                        const std::string& role, const std::string& where) {
  const DbcSignal* s = m.find_signal(name);
  if (!s)
    return Unexpected(where + ": " + role + " signal '" + name + "' not in DBC message " + m.name);
  if (s->multiplex_value || s->is_multiplexor)
    return Unexpected(where + ": " + role + " signal '" + name +
                      "' is multiplexed (not supported here)");
  return s;
}

// A plain signal of message `m` holding an unsigned integer of at most `max_bits` (a counter, a
// status), or the error naming its role.
Expected<const DbcSignal*> unsigned_signal(const DbcMessage& m, const std::string& name,
                                           const std::string& role, const std::string& where,
                                           unsigned max_bits) {
  auto found = plain_signal(m, name, role, where);
  if (!found) return found;
  const DbcSignal& s = **found;
  if (s.is_signed || s.value_type != SignalValueType::kInteger || s.length > max_bits)
    return Unexpected(where + ": " + role + " signal '" + s.name +
                      "' must be an unsigned integer of <= " + std::to_string(max_bits) + " bits");
  return found;
}

// One sensor of a message mapping: its three axis signals, checked against the DBC's units.
Expected<detail::CompiledSensor> compile_sensor(const DbcMessage& m, const SensorMapping& sm,
                                                const std::string& w,
                                                std::vector<std::string>& used) {
  detail::CompiledSensor cs;
  cs.kind = sm.kind;
  cs.sensor_id = sm.sensor_id;
  cs.scale_to_si = sm.scale_to_si;
  cs.mounting = sm.mounting;
  cs.to_body_si = sm.mounting * sm.scale_to_si;
  for (std::size_t k = 0; k < 3; ++k) {
    auto s = plain_signal(m, sm.axes[k], std::string(to_string(sm.kind)) + " axis", w);
    if (!s) return Unexpected(s.error());
    // The DBC names its signal's unit too: one the mapping's kind knows but that scales
    // differently from the mapping's is a contradiction (a mapping saying gauss for a DBC
    // in uT decodes every field 100 times too strong), never a guess at which one is right.
    // A unit the kind does not know ("LSB", "", "counts") says nothing and is not compared.
    const DbcSignal& axis = **s;
    if (const auto dbc_scale = unit_scale_to_si(sm.kind, axis.unit);
        dbc_scale && std::abs(*dbc_scale - sm.scale_to_si) > 1e-12 * std::abs(*dbc_scale))
      return Unexpected(w + ": " + std::string(to_string(sm.kind)) + " axis signal '" + axis.name +
                        "' is in '" + axis.unit + "' in the DBC but the mapping says unit '" +
                        sm.unit + "'; make them agree");
    cs.axes[k] = axis;
    used.push_back(axis.name);
  }
  if (sm.saturated) {
    // Several sensors may share one status signal (the FD frame's IMU_STATUS bits), so it is
    // not among `used`, whose names must have one role each; it may not be an axis, counter or
    // CRC (checked once the message's roles are known).
    auto st = unsigned_signal(m, sm.saturated->signal,
                              std::string(to_string(sm.kind)) + " saturated", w, 32);
    if (!st) return Unexpected(st.error());
    cs.saturated = **st;
    cs.saturated_equals = sm.saturated->equals;
    cs.saturated_mask = sm.saturated->mask;
  }
  return cs;
}

// The sensor's own report that it saturated, from its status signal.
bool reports_saturation(const detail::CompiledSensor& s, const std::uint8_t* data) {
  if (!s.saturated) return false;
  const std::uint64_t raw = extract_raw(*s.saturated, data);
  return s.saturated_equals ? raw == *s.saturated_equals : (raw & *s.saturated_mask) != 0;
}

// The alive counter and CRC of a message mapping, when it names them.
Expected<void> compile_protection(const DbcMessage& m, const MessageMapping& mm,
                                  const std::string& w, detail::CompiledMessage& cm,
                                  std::vector<std::string>& used) {
  if (mm.counter) {
    auto found = unsigned_signal(m, mm.counter->signal, "counter", w, 31);
    if (!found) return Unexpected(found.error());
    const DbcSignal& s = **found;
    cm.counter = s;
    AliveCounterParams p;
    p.modulus = 1u << s.length;
    p.resync_after_rejects = mm.counter->resync_after_rejects;
    p.resync_gap_ns = static_cast<std::int64_t>(mm.counter->resync_gap_s * 1e9);
    cm.checker = AliveCounterChecker(p);
    used.push_back(s.name);
  }
  if (mm.crc) {
    auto found = plain_signal(m, mm.crc->signal, "CRC", w);
    if (!found) return Unexpected(found.error());
    const DbcSignal& s = **found;
    if (s.length != 8 || s.start_bit % 8 != (s.byte_order == ByteOrder::kIntel ? 0u : 7u))
      return Unexpected(w + ": CRC signal '" + s.name + "' must be 8 bits, byte aligned");
    cm.crc = s;
    cm.crc_byte = s.first_byte();
    cm.data_id = mm.crc->data_id ? *mm.crc->data_id : static_cast<std::uint16_t>(m.id & 0xFFFFu);
    used.push_back(s.name);
  }
  return {};
}

// One message mapping compiled against its DBC message.
Expected<detail::CompiledMessage> compile_message(const DbcMessage& m, const MessageMapping& mm,
                                                  const std::string& w) {
  detail::CompiledMessage cm;
  cm.name = m.name;
  cm.id = m.id;
  cm.extended = m.extended;
  cm.fd = m.fd;
  cm.size = m.size;
  std::vector<std::string> used;
  for (const auto& sm : mm.sensors) {
    auto cs = compile_sensor(m, sm, w, used);
    if (!cs) return Unexpected(cs.error());
    cm.sensors.push_back(std::move(*cs));
  }
  if (auto protection = compile_protection(m, mm, w, cm, used); !protection)
    return Unexpected(protection.error());
  for (std::size_t k = 0; k < used.size(); ++k)
    if (std::find(used.begin() + static_cast<std::ptrdiff_t>(k) + 1, used.end(), used[k]) !=
        used.end())
      return Unexpected(w + ": signal '" + used[k] + "' has two roles (axis, counter, CRC)");
  for (const auto& cs : cm.sensors)
    if (cs.saturated && std::find(used.begin(), used.end(), cs.saturated->name) != used.end())
      return Unexpected(w + ": signal '" + cs.saturated->name +
                        "' has two roles (saturated, and axis, counter or CRC)");
  for (const auto& s : m.signals)
    if (std::find(used.begin(), used.end(), s.name) == used.end()) cm.other_signals.push_back(s);
  return cm;
}

// Compiles the mapping against the DBC.
Expected<std::vector<detail::CompiledMessage>> compile(const DbcDatabase& dbc,
                                                       const Mapping& mapping) {
  std::vector<detail::CompiledMessage> out;
  for (std::size_t i = 0; i < mapping.messages.size(); ++i) {
    const MessageMapping& mm = mapping.messages[i];
    const std::string w = "mapping messages[" + std::to_string(i) + "] (" + mm.message + ")";
    if (auto kept = check_no_skipped_dependency(dbc, mm, w); !kept) return Unexpected(kept.error());
    const DbcMessage* m = dbc.find_message(mm.message);
    if (!m) return Unexpected(w + ": no message of that name in the DBC");
    for (const auto& other : out)
      if (other.id == m->id && other.extended == m->extended)
        return Unexpected(w + ": message mapped twice");
    auto cm = compile_message(*m, mm, w);
    if (!cm) return Unexpected(cm.error());
    out.push_back(std::move(*cm));
  }
  return out;
}

}  // namespace

SampleDecoder::SampleDecoder(SampleDecoder&&) noexcept = default;
SampleDecoder::SampleDecoder(const SampleDecoder&) = default;
SampleDecoder& SampleDecoder::operator=(const SampleDecoder&) = default;
SampleDecoder& SampleDecoder::operator=(SampleDecoder&&) noexcept = default;
SampleDecoder::~SampleDecoder() = default;

SampleDecoder::CreateResult SampleDecoder::create(const DbcDatabase& dbc, const Mapping& mapping) {
  auto messages = compile(dbc, mapping);
  if (!messages) return Unexpected(printable(messages.error()));  // it quotes the files
  SampleDecoder d;
  d.messages_ = std::move(*messages);
  for (std::uint32_t i = 0; i < d.messages_.size(); ++i)
    d.index_.emplace_back(key_of(d.messages_[i].id, d.messages_[i].extended), i);
  std::sort(d.index_.begin(), d.index_.end());
  return d;
}

void SampleDecoder::reset() {
  counters_ = {};
  for (auto& m : messages_) {
    m.checker.reset();
    m.seen = false;
    for (auto& s : m.sensors) s.sequence = 0;
  }
}

std::optional<std::uint32_t> SampleDecoder::message_index(const CanFrame& frame) const {
  const std::uint32_t key = key_of(frame.id, frame.extended);
  auto it = std::lower_bound(index_.begin(), index_.end(), std::make_pair(key, std::uint32_t{0}));
  if (it == index_.end() || it->first != key) return std::nullopt;
  return it->second;
}

bool SampleDecoder::maps(const CanFrame& frame) const {
  return !frame.remote && !frame.error && message_index(frame);
}

FrameVerdict SampleDecoder::decode(const CanFrame& frame, std::vector<SensorSample>& out) {
  ++counters_.frames;
  if (frame.remote || frame.error) {
    ++counters_.non_data;
    return FrameVerdict::kNonData;
  }
  const auto index = message_index(frame);
  if (!index) {
    ++counters_.unknown_id;
    return FrameVerdict::kUnknownId;
  }
  detail::CompiledMessage& m = messages_[*index];
  if (frame.len < m.size) {
    ++counters_.dlc_too_short;
    return FrameVerdict::kDlcTooShort;
  }
  std::uint32_t common_flags = 0;
  if (const auto refused = check_integrity(m, frame, common_flags)) return *refused;
  const bool any_sample = decode_sensors(m, frame, common_flags, out);
  m.seen = true;
  if (!any_sample) {
    ++counters_.frames_non_finite;
    return FrameVerdict::kNonFinite;
  }
  ++counters_.frames_decoded;
  return FrameVerdict::kDecoded;
}

std::optional<FrameVerdict> SampleDecoder::check_integrity(detail::CompiledMessage& m,
                                                           const CanFrame& frame,
                                                           std::uint32_t& common_flags) {
  const std::uint8_t* data = frame.data.data();
  if (m.crc && data[m.crc_byte] != compute_e2e_crc(m.data_id, data, m.size, m.crc_byte)) {
    ++counters_.crc_errors;
    return FrameVerdict::kCrcError;
  }
  common_flags = (m.crc || m.counter) ? 0u : kSampleUnchecked;
  if (!m.counter) return std::nullopt;
  const CounterCheck c = m.checker.check(extract_raw(*m.counter, data), frame.stamp_ns);
  switch (c.verdict) {
    case CounterVerdict::kRepeated:
      ++counters_.counter_repeated;
      return FrameVerdict::kCounterRepeated;
    case CounterVerdict::kStale:
      ++counters_.counter_stale;
      return FrameVerdict::kCounterStale;
    case CounterVerdict::kFramesLost:
      counters_.frames_lost += c.lost;
      common_flags |= kSampleFramesLost;
      break;
    case CounterVerdict::kInitial:
      if (m.seen) ++counters_.counter_resyncs;
      common_flags |= kSampleResynced;
      break;
    case CounterVerdict::kOk:
      break;
  }
  return std::nullopt;
}

bool SampleDecoder::decode_sensors(detail::CompiledMessage& m, const CanFrame& frame,
                                   std::uint32_t common_flags, std::vector<SensorSample>& out) {
  const std::uint8_t* data = frame.data.data();
  bool any_sample = false;
  for (auto& s : m.sensors) {
    Eigen::Vector3d v;
    std::uint32_t flags = common_flags;
    for (int k = 0; k < 3; ++k) {
      const DbcSignal& sig = s.axes[static_cast<std::size_t>(k)];
      const double p = raw_to_physical(sig, extract_raw(sig, data));
      if (sig.has_range() && (p < sig.minimum || p > sig.maximum)) flags |= kSampleOutOfRange;
      v[k] = p;
    }
    const Eigen::Vector3d body = s.to_body_si * v;
    // The mounting rotation mixes the axes, so one NaN or inf axis would corrupt the others:
    // the whole sample is refused and counted (a float signal sent NaN, or a value overflowing).
    if (!body.allFinite()) {
      ++counters_.non_finite;
      ++s.sequence;
      continue;
    }
    if (reports_saturation(s, data)) {
      flags |= kSampleSaturated;
      ++counters_.saturated;
    }
    if (flags & kSampleOutOfRange) ++counters_.out_of_range;
    SensorSample& out_sample = out.emplace_back();
    out_sample.kind = s.kind;
    out_sample.sensor_id = s.sensor_id;
    out_sample.value = body;
    out_sample.stamp_ns = frame.stamp_ns;
    out_sample.flags = flags;
    out_sample.frame_id = frame.id;
    out_sample.sequence = s.sequence++;
    ++counters_.samples;
    any_sample = true;
  }
  return any_sample;
}

// ---- encoder ------------------------------------------------------------------------------------
namespace {

// `v` held within what the signal's raw field can carry. An unsigned 16-bit field with a range
// of [-1300|1300] cannot carry -25: it went out as 0 and was not counted, being within the
// range. (A value past the range that the field holds goes out as it is, for the decoder to
// flag out_of_range, as a sensor sending past its declared range would.)
double within_field(const DbcSignal& sig, double v) {
  if (sig.value_type != SignalValueType::kInteger || sig.length >= 64) return v;
  const double raw_lo = sig.is_signed ? -std::ldexp(1.0, static_cast<int>(sig.length) - 1) : 0.0;
  const double raw_hi = sig.is_signed ? std::ldexp(1.0, static_cast<int>(sig.length) - 1) - 1.0
                                      : std::ldexp(1.0, static_cast<int>(sig.length)) - 1.0;
  const double a = raw_lo * sig.factor + sig.offset, b = raw_hi * sig.factor + sig.offset;
  return std::clamp(v, std::min(a, b), std::max(a, b));
}

}  // namespace

struct SampleEncoder::State {
  std::vector<detail::CompiledMessage> messages;
  std::uint64_t out_of_range = 0;
  detail::CompiledMessage& find(std::string_view name) {
    for (auto& m : messages)
      if (m.name == name) return m;
    throw std::invalid_argument("SampleEncoder: no mapped message " + std::string(name));
  }
};

SampleEncoder::SampleEncoder(SampleEncoder&&) noexcept = default;
SampleEncoder& SampleEncoder::operator=(SampleEncoder&&) noexcept = default;
SampleEncoder::~SampleEncoder() = default;

SampleEncoder::CreateResult SampleEncoder::create(const DbcDatabase& dbc, const Mapping& mapping) {
  auto messages = compile(dbc, mapping);
  if (!messages) return Unexpected(printable(messages.error()));  // it quotes the files
  SampleEncoder e;
  e.state_ = std::make_unique<State>();
  e.state_->messages = std::move(*messages);
  return e;
}

std::vector<std::string> SampleEncoder::message_names() const {
  std::vector<std::string> names;
  for (const auto& m : state_->messages) names.push_back(m.name);
  return names;
}

std::vector<SensorKind> SampleEncoder::sensors_of(std::string_view message) const {
  std::vector<SensorKind> kinds;
  for (const auto& s : state_->find(message).sensors) kinds.push_back(s.kind);
  return kinds;
}

std::uint64_t SampleEncoder::values_out_of_range() const {
  return state_->out_of_range;
}

void SampleEncoder::set_next_counter(std::string_view message, std::uint64_t counter) {
  state_->find(message).next_counter = counter;
}

CanFrame SampleEncoder::encode(std::string_view message, const BodyValues& values,
                               std::int64_t stamp_ns) {
  detail::CompiledMessage& m = state_->find(message);
  CanFrame f;
  f.id = m.id;
  f.extended = m.extended;
  f.len = static_cast<std::uint8_t>(m.size);
  f.fd = m.fd;
  f.stamp_ns = stamp_ns;
  std::uint8_t* data = f.data.data();
  for (const auto& s : m.sensors) {
    const std::optional<Eigen::Vector3d>* body = s.kind == SensorKind::kMag     ? &values.mag
                                                 : s.kind == SensorKind::kAccel ? &values.accel
                                                                                : &values.gyro;
    bool beyond_range = false;  // as the sensor at the end of its range, it reports saturation
    for (std::size_t k = 0; k < 3; ++k) {
      if (!body->has_value()) {
        insert_raw(s.axes[k], 0, data);
        continue;
      }
      const Eigen::Vector3d sensor = s.mounting.transpose() * (**body) / s.scale_to_si;
      const double v = sensor[static_cast<Eigen::Index>(k)];
      const DbcSignal& sig = s.axes[k];
      if (!std::isfinite(v)) {
        ++state_->out_of_range;
        beyond_range = true;
        encode_signal(sig, v, data);
        continue;
      }
      const double sent = within_field(sig, v);
      if (sent != v || (sig.has_range() && (v < sig.minimum || v > sig.maximum))) {
        ++state_->out_of_range;
        beyond_range = true;
      }
      encode_signal(sig, sent, data);
    }
    if (s.saturated && (values.saturated[static_cast<std::size_t>(s.kind)] || beyond_range)) {
      const std::uint64_t now = extract_raw(*s.saturated, data);  // a shared field's other bits
      insert_raw(*s.saturated, s.saturated_equals ? *s.saturated_equals : now | *s.saturated_mask,
                 data);
    }
  }
  if (m.counter) {
    const std::uint64_t modulus = std::uint64_t{1} << m.counter->length;
    insert_raw(*m.counter, m.next_counter % modulus, data);
    m.next_counter = (m.next_counter + 1) % modulus;
  }
  if (m.crc) data[m.crc_byte] = compute_e2e_crc(m.data_id, data, m.size, m.crc_byte);
  return f;
}

}  // namespace ecompass::transport
