#include "ecompass/calibration/calibration_json.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "atomic_file.hpp"
#include "ecompass/calibration/calibration_check.hpp"
#include "json_text.hpp"

namespace ecompass::calibration {

namespace {

using nlohmann::json;

// A calibration file is a few hundred bytes; anything this large is not one.
constexpr std::size_t kMaxCalibrationFileBytes = 1 << 20;

json number_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

// Reads an optional number: absent or null gives NaN; anything but a number is an error.
Expected<void> optional_number(const json& j, const char* key, double& out) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return {};
  if (!it->is_number()) return Unexpected(std::string("key '") + key + "' is not a number");
  out = it->get<double>();
  return {};
}

Expected<void> optional_string(const json& j, const char* key, std::string& out) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return {};
  if (!it->is_string()) return Unexpected(std::string("key '") + key + "' is not a string");
  out = it->get<std::string>();
  return {};
}

// The optional figures, when present, must be what they say (NaN: absent).
Expected<void> check_metrics(const MagCalibrationFile& cal) {
  auto absent = [](double v) { return std::isnan(v); };
  if (!absent(cal.dip_deg) && !(std::abs(cal.dip_deg) <= 90.0))
    return Unexpected("key 'dip_deg' is not within -90..90");
  if (!absent(cal.fit_error_pct) && !(cal.fit_error_pct >= 0.0 && cal.fit_error_pct < 1e6))
    return Unexpected("key 'fit_error_pct' is not a percentage >= 0");
  if (!absent(cal.coverage_pct) && !(cal.coverage_pct >= 0.0 && cal.coverage_pct <= 100.0))
    return Unexpected("key 'coverage_pct' is not within 0..100");
  if (!absent(cal.heading_uncertainty_deg) &&
      !(cal.heading_uncertainty_deg >= 0.0 && cal.heading_uncertainty_deg <= 360.0))
    return Unexpected("key 'heading_uncertainty_deg' is not within 0..360");
  Model model;
  if (!cal.model.empty() && (!parse_model(cal.model, model) || model == Model::kAuto))
    return Unexpected("key 'model' is not sphere, diag or full");
  if (!cal.quality.empty() && cal.quality != "good" && cal.quality != "poor")
    return Unexpected("key 'quality' is not good or poor");
  return {};
}

bool finite_number(const json& v, double& out) {
  if (!v.is_number()) return false;
  out = v.get<double>();
  return std::isfinite(out);
}

}  // namespace

std::string calibration_to_json(const MagCalibrationFile& cal) {
  json j;
  j["hard_iron_uT"] = {cal.hard_iron_uT.x(), cal.hard_iron_uT.y(), cal.hard_iron_uT.z()};
  json rows = json::array();
  for (int r = 0; r < 3; ++r)
    rows.push_back({cal.soft_iron(r, 0), cal.soft_iron(r, 1), cal.soft_iron(r, 2)});
  j["soft_iron"] = rows;
  j["field_uT"] = number_or_null(cal.field_uT);
  j["dip_deg"] = number_or_null(cal.dip_deg);
  j["fit_error_pct"] = number_or_null(cal.fit_error_pct);
  j["coverage_pct"] = number_or_null(cal.coverage_pct);
  j["heading_uncertainty_deg"] = number_or_null(cal.heading_uncertainty_deg);
  j["model"] = cal.model;
  j["samples"] = cal.samples;
  j["quality"] = cal.quality;
  j["hint"] = cal.hint;
  j["reason"] = cal.reason;
  return j.dump(2) + "\n";
}

namespace {

// The required keys: hard_iron_uT [3], soft_iron [3][3], field_uT, finite numbers.
Expected<void> read_required(const json& j, MagCalibrationFile& cal) {
  auto hi = j.find("hard_iron_uT");
  if (hi == j.end()) return Unexpected("missing key 'hard_iron_uT'");
  if (!hi->is_array() || hi->size() != 3)
    return Unexpected("key 'hard_iron_uT' is not an array of 3 numbers");
  for (int i = 0; i < 3; ++i) {
    if (!finite_number((*hi)[static_cast<std::size_t>(i)], cal.hard_iron_uT[i]))
      return Unexpected("key 'hard_iron_uT' is not an array of 3 finite numbers");
  }
  auto si = j.find("soft_iron");
  if (si == j.end()) return Unexpected("missing key 'soft_iron'");
  bool shape_ok = si->is_array() && si->size() == 3;
  for (std::size_t r = 0; shape_ok && r < 3; ++r) {
    const json& row = (*si)[r];
    shape_ok = row.is_array() && row.size() == 3;
    for (std::size_t c = 0; shape_ok && c < 3; ++c) {
      shape_ok = finite_number(row[c], cal.soft_iron(static_cast<int>(r), static_cast<int>(c)));
    }
  }
  if (!shape_ok) return Unexpected("key 'soft_iron' is not a 3x3 array of finite numbers");
  auto fi = j.find("field_uT");
  if (fi == j.end()) return Unexpected("missing key 'field_uT'");
  if (!fi->is_number()) return Unexpected("key 'field_uT' is not a number");
  cal.field_uT = fi->get<double>();
  return {};
}

// The optional keys, each checked when present.
Expected<void> read_optional(const json& j, MagCalibrationFile& cal) {
  for (auto [key, out] :
       {std::pair{"dip_deg", &cal.dip_deg}, std::pair{"fit_error_pct", &cal.fit_error_pct},
        std::pair{"coverage_pct", &cal.coverage_pct},
        std::pair{"heading_uncertainty_deg", &cal.heading_uncertainty_deg}}) {
    if (auto read = optional_number(j, key, *out); !read) return read;
  }
  for (auto [key, out] : {std::pair{"model", &cal.model}, std::pair{"quality", &cal.quality},
                          std::pair{"hint", &cal.hint}, std::pair{"reason", &cal.reason}}) {
    if (auto read = optional_string(j, key, *out); !read) return read;
  }
  if (auto checked = check_metrics(cal); !checked) return checked;
  auto sa = j.find("samples");
  if (sa != j.end() && !sa->is_null()) {
    if (!sa->is_number_unsigned()) return Unexpected("key 'samples' is not a non-negative integer");
    cal.samples = sa->get<std::size_t>();
  }
  return {};
}

// An unknown key is refused naming it, as in the mapping YAML: a typo ("dip" for "dip_deg") must
// not be dropped without a word.
Expected<void> check_known_keys(const json& j) {
  static const std::set<std::string> kKnown = {"hard_iron_uT",
                                               "soft_iron",
                                               "field_uT",
                                               "dip_deg",
                                               "fit_error_pct",
                                               "coverage_pct",
                                               "heading_uncertainty_deg",
                                               "model",
                                               "samples",
                                               "quality",
                                               "hint",
                                               "reason"};
  for (const auto& item : j.items()) {
    if (kKnown.count(item.key()) == 0) {
      std::string known;
      for (const auto& k : kKnown) known += (known.empty() ? "" : ", ") + k;
      return Unexpected("unknown key '" + item.key().substr(0, 40) + "' (known: " + known + ")");
    }
  }
  return {};
}

}  // namespace

Expected<MagCalibrationFile> parse_calibration_json(const std::string& text) {
  const auto j = parse_json_text(text);
  if (!j) return Unexpected(j.error());
  if (!j->is_object()) return Unexpected("not a JSON object");
  if (auto known = check_known_keys(*j); !known) return Unexpected(known.error());
  MagCalibrationFile cal;
  if (auto read = read_required(*j, cal); !read) return Unexpected(read.error());
  if (auto problem = check_calibration(cal.as_calibration()); !problem.empty())
    return Unexpected(problem);
  if (auto read = read_optional(*j, cal); !read) return Unexpected(read.error());
  return cal;
}

Expected<MagCalibrationFile> load_calibration_json(const std::string& path) {
  const auto text = cli::read_file(path, kMaxCalibrationFileBytes);
  if (!text) return Unexpected(text.error());
  auto cal = parse_calibration_json(*text);
  if (!cal) return Unexpected(path + ": " + cal.error());
  return cal;
}

}  // namespace ecompass::calibration
