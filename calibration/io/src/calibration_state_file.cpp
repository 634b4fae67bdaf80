#include "ecompass/calibration/calibration_state_file.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <system_error>

#include "atomic_file.hpp"
#include "json_text.hpp"

namespace ecompass::calibration {

namespace {

using nlohmann::json;

// The state holds at most a few thousand readings (~100 bytes each); far below this.
constexpr std::size_t kMaxStateFileBytes = std::size_t{64} << 20;

// Every stamp in a state came from a DDS sample (the calibrator's cores take only those), whose
// Stamp holds int32 seconds: as dds::kMaxStampNs (components/include/ecompass/dds/time.hpp),
// 2038-01-19T03:14:07.999999999Z. A later one would be published as a wrapped 1901 stamp.
constexpr std::int64_t kMaxTopicStampNs = 2147483647LL * 1000000000LL + 999999999LL;

// Why `ns`, a stamp of the state named `what`, cannot be one the calibrator stored, or empty:
// before 1970, or after what a topic's Stamp holds. A stamp ahead of the host clock is not
// refused: a vehicle's computer often boots with its clock behind (no RTC, before NTP), and its
// saved calibration would be thrown away at every such start.
std::string stamp_problem(const std::string& what, std::int64_t ns) {
  if (ns < 0) return what + ": " + std::to_string(ns) + " ns is before 1970 (negative)";
  if (ns > kMaxTopicStampNs)
    return what + ": " + std::to_string(ns) +
           " ns is after 2038-01-19T03:14:07Z, the last time a DDS Stamp holds";
  return {};
}

json vec(const Eigen::Vector3d& v) {
  if (!v.allFinite()) return nullptr;
  return json::array({v.x(), v.y(), v.z()});
}
json num(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

bool read_vec(const json& j, Eigen::Vector3d& out) {
  if (!j.is_array() || j.size() != 3) return false;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!j[i].is_number()) return false;
    out[static_cast<int>(i)] = j[i].get<double>();
    if (!std::isfinite(out[static_cast<int>(i)])) return false;
  }
  return true;
}
std::string read_str(const json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_string()) return {};
  return it->get<std::string>();
}
double read_num(const json& j, const char* key) {
  auto it = j.find(key);
  return (it != j.end() && it->is_number()) ? it->get<double>()
                                            : std::numeric_limits<double>::quiet_NaN();
}
// A counter: a non-negative integer (a negative one would wrap to 2^64 - 1).
Expected<void> read_count(const json& j, const char* key, std::size_t& out) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_number_unsigned())
    return Unexpected(std::string("key '") + key + "' is missing or not a non-negative integer");
  out = it->get<std::size_t>();
  return {};
}

json current_to_json(const OnlineCalibrator::Current& current) {
  const FitResult& f = current.fit;
  json c;
  c["accepted_ns"] = current.accepted_ns;
  c["hard_iron_uT"] = vec(f.calibration.hard_iron_uT);
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(vec(f.calibration.soft_iron.row(r).transpose()));
  c["soft_iron"] = rows;
  c["field_uT"] = num(f.calibration.field_uT);
  c["model"] = to_string(f.model);
  c["quality"] = to_string(f.quality);
  c["reason"] = f.reason;
  c["hint"] = f.hint;
  c["samples"] = f.metrics.samples;
  c["dip_deg"] = num(f.metrics.dip_deg);
  c["fit_error_pct"] = num(f.metrics.fit_error_pct);
  c["coverage_pct"] = num(f.metrics.coverage_pct);
  c["heading_uncertainty_deg"] = num(f.metrics.heading_uncertainty_deg);
  c["condition_number"] = num(f.metrics.condition_number);
  return c;
}

// The shape of "current"; its plausibility is OnlineCalibrator::setState's to judge.
Expected<OnlineCalibrator::Current> current_from_json(const json& c) {
  OnlineCalibrator::Current cur;
  FitResult& f = cur.fit;
  // Each key checked on its own, so that the message names what is wrong ("key 'current' is
  // malformed" left a user to guess which of nine).
  if (!c.is_object()) return Unexpected("key 'current' is not an object");
  if (!read_vec(c.value("hard_iron_uT", json()), f.calibration.hard_iron_uT))
    return Unexpected("current.hard_iron_uT: expected 3 finite numbers");
  const json rows = c.value("soft_iron", json());
  if (!rows.is_array() || rows.size() != 3)
    return Unexpected("current.soft_iron: expected 3 rows of 3 numbers");
  for (std::size_t r = 0; r < 3; ++r) {
    Eigen::Vector3d row;
    if (!read_vec(rows[r], row))
      return Unexpected("current.soft_iron row " + std::to_string(r) +
                        ": expected 3 finite numbers");
    f.calibration.soft_iron.row(static_cast<int>(r)) = row.transpose();
  }
  Model m = Model::kAuto;
  if (!parse_model(read_str(c, "model"), m))
    return Unexpected("current.model: expected sphere, diag or full, got '" +
                      read_str(c, "model").substr(0, 40) + "'");
  if (!c.contains("accepted_ns") || !c["accepted_ns"].is_number_integer())
    return Unexpected(
        "current.accepted_ns: expected a whole number of ns since the epoch (an exponent such "
        "as 9e18 is a floating-point number)");
  const std::string quality = read_str(c, "quality");
  if (quality != "good" && quality != "poor")
    return Unexpected("current.quality: expected good or poor, got '" + quality.substr(0, 40) +
                      "'");
  f.calibration.field_uT = read_num(c, "field_uT");
  f.model = m;
  f.rejection = Rejection::kNone;
  f.quality = quality == "good" ? Quality::kGood : Quality::kPoor;
  f.reason = read_str(c, "reason");
  f.hint = read_str(c, "hint");
  const json samples = c.value("samples", json(0));
  f.metrics.samples = samples.is_number_unsigned() ? samples.get<std::size_t>() : 0;
  f.metrics.field_uT = f.calibration.field_uT;
  f.metrics.dip_deg = read_num(c, "dip_deg");
  f.metrics.fit_error_pct = read_num(c, "fit_error_pct");
  f.metrics.coverage_pct = read_num(c, "coverage_pct");
  f.metrics.heading_uncertainty_deg = read_num(c, "heading_uncertainty_deg");
  f.metrics.condition_number = read_num(c, "condition_number");
  cur.accepted_ns = c["accepted_ns"].get<std::int64_t>();
  return cur;
}

Expected<std::vector<OnlineCalibrator::Sample>> samples_from_json(const json& samples) {
  if (!samples.is_array()) return Unexpected("key 'samples' is not an array");
  std::vector<OnlineCalibrator::Sample> out;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const json& s = samples[i];
    OnlineCalibrator::Sample smp;
    if (!s.is_object() || !s.contains("t_ns") || !s["t_ns"].is_number_integer() ||
        !read_vec(s.value("mag_uT", json()), smp.mag_uT)) {
      return Unexpected("sample " + std::to_string(i) + " is malformed");
    }
    smp.time_ns = s["t_ns"].get<std::int64_t>();
    if (auto why = stamp_problem("sample " + std::to_string(i) + " t_ns", smp.time_ns);
        !why.empty())
      return Unexpected(why);
    const json acc = s.value("accel_mps2", json());
    if (!acc.is_null() && !read_vec(acc, smp.accel_mps2))
      return Unexpected("sample " + std::to_string(i) + " has a malformed accel_mps2");
    out.push_back(smp);
  }
  return out;
}

Expected<OnlineCalibrator::State> state_from_json(const json& j) {
  if (!j.is_object() || read_str(j, "format") != "ecompass-online-calibrator")
    return Unexpected("not an ecompass online calibrator state (key 'format')");
  if (j.value("version", json()) != json(1))
    return Unexpected("unsupported version (key 'version')");
  auto samples = j.find("samples");
  if (samples == j.end()) return Unexpected("missing key 'samples'");
  OnlineCalibrator::State state;
  auto buffer = samples_from_json(*samples);
  if (!buffer) return Unexpected(buffer.error());
  state.buffer = *std::move(buffer);
  for (auto [key, out] :
       {std::pair{"next_slot", &state.next_slot}, std::pair{"since_refit", &state.since_refit},
        std::pair{"fed", &state.fed}, std::pair{"refits", &state.refits},
        std::pair{"accepted", &state.accepted}, std::pair{"rejected", &state.rejected}}) {
    if (auto read = read_count(j, key, *out); !read) return Unexpected(read.error());
  }
  state.last_reason = read_str(j, "last_reason");
  auto c = j.find("current");
  if (c == j.end()) return Unexpected("missing key 'current'");
  if (!c->is_null()) {
    auto current = current_from_json(*c);
    if (!current) return Unexpected(current.error());
    if (auto why = stamp_problem("current.accepted_ns", current->accepted_ns); !why.empty())
      return Unexpected(why);
    state.current = *std::move(current);
  }
  return state;
}

// "20261217T091800Z": when a corrupt state was kept aside.
std::string utc_stamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

// Renames a corrupt state out of the way; returns what happened, for the message.
std::string keep_aside(const std::string& path) {
  namespace fs = std::filesystem;
  std::string aside = path + ".corrupt-" + utc_stamp();
  std::error_code ec;
  for (int k = 1; fs::exists(aside, ec); ++k)
    aside = path + ".corrupt-" + utc_stamp() + "-" + std::to_string(k);
  fs::rename(path, aside, ec);
  if (ec) return "could not keep it aside (" + ec.message() + ")";
  return "kept aside as " + aside;
}

// Whether `path` exists and is something other than a regular file.
bool exists_but_not_regular(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode);
}

}  // namespace

std::string calibrator_state_to_json(const OnlineCalibrator& calibrator) {
  const OnlineCalibrator::State state = calibrator.getState();
  json j;
  j["format"] = "ecompass-online-calibrator";
  j["version"] = 1;
  json samples = json::array();
  for (const auto& s : state.buffer) {
    samples.push_back(
        {{"t_ns", s.time_ns}, {"mag_uT", vec(s.mag_uT)}, {"accel_mps2", vec(s.accel_mps2)}});
  }
  j["samples"] = samples;
  j["next_slot"] = state.next_slot;
  j["since_refit"] = state.since_refit;
  j["fed"] = state.fed;
  j["refits"] = state.refits;
  j["accepted"] = state.accepted;
  j["rejected"] = state.rejected;
  j["last_reason"] = state.last_reason;
  j["current"] = state.current ? current_to_json(*state.current) : json(nullptr);
  return j.dump();
}

Expected<OnlineCalibrator> calibrator_state_from_json(const std::string& text,
                                                      const OnlineCalibrator::Params& params) {
  const auto j = parse_json_text(text);
  if (!j) return Unexpected("calibrator state: " + j.error());
  const auto state = state_from_json(*j);
  if (!state) return Unexpected("calibrator state: " + state.error());
  OnlineCalibrator calibrator(params);
  if (const std::string why = calibrator.setState(*state); !why.empty())
    return Unexpected("calibrator state: " + why);
  return calibrator;
}

Expected<void> save_calibrator_state(const std::string& path, const OnlineCalibrator& calibrator) {
  if (exists_but_not_regular(path))
    return Unexpected(path + ": not a regular file, not replaced by the calibrator state");
  return cli::write_file_atomically(path, calibrator_state_to_json(calibrator) + "\n");
}

Expected<OnlineCalibrator> read_calibrator_state(const std::string& path,
                                                 const OnlineCalibrator::Params& params) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return Unexpected(errno == ENOENT ? path + ": no saved calibrator state"
                                      : path + ": cannot read the calibrator state (" +
                                            std::strerror(errno) + ")");
  }
  if (!S_ISREG(st.st_mode))
    return Unexpected(path + ": not a regular file; the state will not be saved there");
  if (static_cast<std::uintmax_t>(st.st_size) > kMaxStateFileBytes) {
    return Unexpected(path + ": corrupt: " + std::to_string(st.st_size) +
                      " bytes, larger than any calibrator state; " + keep_aside(path));
  }
  const auto text = cli::read_file(path, kMaxStateFileBytes);
  if (!text) return Unexpected(text.error());
  auto loaded = calibrator_state_from_json(*text, params);
  if (!loaded) return Unexpected(path + ": corrupt: " + loaded.error() + "; " + keep_aside(path));
  return std::move(*loaded);
}

OnlineCalibrator load_calibrator_state(const std::string& path,
                                       const OnlineCalibrator::Params& params,
                                       std::string& message) {
  message.clear();
  auto loaded = read_calibrator_state(path, params);
  if (loaded) return *std::move(loaded);
  message = loaded.error() + "; starting clean";
  return OnlineCalibrator(params);
}

Expected<std::string> keep_state_before_reset(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return std::string();
    return Unexpected(path + ": cannot keep the previous state aside (" + std::strerror(errno) +
                      ")");
  }
  if (!S_ISREG(st.st_mode)) return std::string();  // never ours: the reset does not replace it
  const auto text = cli::read_file(path, kMaxStateFileBytes);
  if (!text) return Unexpected("cannot keep the previous state aside: " + text.error());
  const std::string copy = path + ".before-reset";
  if (auto written = cli::write_file_atomically(copy, *text); !written)
    return Unexpected("cannot keep the previous state aside: " + written.error());
  return copy;
}

}  // namespace ecompass::calibration
