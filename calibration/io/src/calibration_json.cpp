#include "ecompass/calibration/calibration_json.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <nlohmann/json.hpp>

#include "atomic_file.hpp"
#include "ecompass/calibration/calibration_check.hpp"
#include "json_text.hpp"

namespace ecompass::cli {

namespace {

using nlohmann::json;

// A calibration file is a few hundred bytes; anything this large is not one.
constexpr std::size_t kMaxCalibrationFileBytes = 1 << 20;

json number_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

// Reads an optional number: absent or null gives NaN; anything but a number is an error.
bool optional_number(const json& j, const char* key, double& out, std::string& error) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return true;
  if (!it->is_number()) {
    error = std::string("key '") + key + "' is not a number";
    return false;
  }
  out = it->get<double>();
  return true;
}

bool optional_string(const json& j, const char* key, std::string& out, std::string& error) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return true;
  if (!it->is_string()) {
    error = std::string("key '") + key + "' is not a string";
    return false;
  }
  out = it->get<std::string>();
  return true;
}

// The optional figures, when present, must be what they say (NaN: absent).
std::string metrics_problem(const MagCalibrationFile& cal) {
  auto absent = [](double v) { return std::isnan(v); };
  if (!absent(cal.dip_deg) && !(std::abs(cal.dip_deg) <= 90.0))
    return "key 'dip_deg' is not within -90..90";
  if (!absent(cal.fit_error_pct) && !(cal.fit_error_pct >= 0.0 && cal.fit_error_pct < 1e6))
    return "key 'fit_error_pct' is not a percentage >= 0";
  if (!absent(cal.coverage_pct) && !(cal.coverage_pct >= 0.0 && cal.coverage_pct <= 100.0))
    return "key 'coverage_pct' is not within 0..100";
  if (!absent(cal.heading_uncertainty_deg) &&
      !(cal.heading_uncertainty_deg >= 0.0 && cal.heading_uncertainty_deg <= 360.0))
    return "key 'heading_uncertainty_deg' is not within 0..360";
  calibration::Model model;
  if (!cal.model.empty() &&
      (!calibration::parse_model(cal.model, model) || model == calibration::Model::kAuto))
    return "key 'model' is not sphere, diag or full";
  if (!cal.quality.empty() && cal.quality != "good" && cal.quality != "poor")
    return "key 'quality' is not good or poor";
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

std::optional<MagCalibrationFile> parse_calibration_json(const std::string& text,
                                                         std::string& error) {
  json j = parse_json_text(text, error);
  if (j.is_discarded()) return std::nullopt;
  if (!j.is_object()) {
    error = "not a JSON object";
    return std::nullopt;
  }
  MagCalibrationFile cal;
  auto hi = j.find("hard_iron_uT");
  if (hi == j.end()) {
    error = "missing key 'hard_iron_uT'";
    return std::nullopt;
  }
  if (!hi->is_array() || hi->size() != 3) {
    error = "key 'hard_iron_uT' is not an array of 3 numbers";
    return std::nullopt;
  }
  for (int i = 0; i < 3; ++i) {
    if (!finite_number((*hi)[static_cast<std::size_t>(i)], cal.hard_iron_uT[i])) {
      error = "key 'hard_iron_uT' is not an array of 3 finite numbers";
      return std::nullopt;
    }
  }
  auto si = j.find("soft_iron");
  if (si == j.end()) {
    error = "missing key 'soft_iron'";
    return std::nullopt;
  }
  bool shape_ok = si->is_array() && si->size() == 3;
  for (std::size_t r = 0; shape_ok && r < 3; ++r) {
    const json& row = (*si)[r];
    shape_ok = row.is_array() && row.size() == 3;
    for (std::size_t c = 0; shape_ok && c < 3; ++c) {
      shape_ok = finite_number(row[c], cal.soft_iron(static_cast<int>(r), static_cast<int>(c)));
    }
  }
  if (!shape_ok) {
    error = "key 'soft_iron' is not a 3x3 array of finite numbers";
    return std::nullopt;
  }
  auto fi = j.find("field_uT");
  if (fi == j.end()) {
    error = "missing key 'field_uT'";
    return std::nullopt;
  }
  if (!fi->is_number()) {
    error = "key 'field_uT' is not a number";
    return std::nullopt;
  }
  cal.field_uT = fi->get<double>();
  if (auto problem = calibration::check_calibration(cal.as_calibration()); !problem.empty()) {
    error = problem;
    return std::nullopt;
  }
  if (!optional_number(j, "dip_deg", cal.dip_deg, error) ||
      !optional_number(j, "fit_error_pct", cal.fit_error_pct, error) ||
      !optional_number(j, "coverage_pct", cal.coverage_pct, error) ||
      !optional_number(j, "heading_uncertainty_deg", cal.heading_uncertainty_deg, error) ||
      !optional_string(j, "model", cal.model, error) ||
      !optional_string(j, "quality", cal.quality, error) ||
      !optional_string(j, "hint", cal.hint, error) ||
      !optional_string(j, "reason", cal.reason, error)) {
    return std::nullopt;
  }
  if (auto problem = metrics_problem(cal); !problem.empty()) {
    error = problem;
    return std::nullopt;
  }
  auto sa = j.find("samples");
  if (sa != j.end() && !sa->is_null()) {
    if (!sa->is_number_unsigned()) {
      error = "key 'samples' is not a non-negative integer";
      return std::nullopt;
    }
    cal.samples = sa->get<std::size_t>();
  }
  return cal;
}

std::optional<MagCalibrationFile> load_calibration_json(const std::string& path,
                                                        std::string& error) {
  std::string text;
  if (!read_file(path, text, error, kMaxCalibrationFileBytes)) return std::nullopt;
  std::string what;
  auto cal = parse_calibration_json(text, what);
  if (!cal) error = path + ": " + what;
  return cal;
}

}  // namespace ecompass::cli
