#include "ecompass/calibration/online_calibrator.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <nlohmann/json.hpp>

#include "ecompass/calibration/coverage.hpp"

namespace ecompass::calibration {

namespace {
using nlohmann::json;

json vec(const Eigen::Vector3d& v) {
  if (!v.allFinite()) return nullptr;
  return json::array({v.x(), v.y(), v.z()});
}
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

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
  return (it != j.end() && it->is_number()) ? it->get<double>() : std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

double OnlineCalibrator::separation_scale() const {
  if (current_) return current_->fit.calibration.field_uT;
  if (buffer_.size() < 10) return 50.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : buffer_) mean += s.mag_uT;
  mean /= static_cast<double>(buffer_.size());
  double ss = 0.0;
  for (const auto& s : buffer_) ss += (s.mag_uT - mean).squaredNorm();
  // Floor at the weakest field the fit accepts: a module at rest (a parked vehicle) spreads its
  // readings only by noise, and without a floor every noisy repeat would be kept and refitted.
  return std::max(std::sqrt(ss / static_cast<double>(buffer_.size())), params_.fit.min_field_uT);
}

bool OnlineCalibrator::near_duplicate(const Eigen::Vector3d& mag) const {
  const double d = params_.min_separation_pct / 100.0 * separation_scale();
  const double d2 = d * d;
  for (const auto& s : buffer_) {
    if ((s.mag_uT - mag).squaredNorm() < d2) return true;
  }
  return false;
}

OnlineCalibrator::Event OnlineCalibrator::update(std::int64_t time_ns, const Eigen::Vector3d& mag_uT,
                                                 const Eigen::Vector3d* accel_mps2) {
  ++fed_;
  if (!mag_uT.allFinite() || near_duplicate(mag_uT)) return Event::kDropped;
  Sample s;
  s.time_ns = time_ns;
  s.mag_uT = mag_uT;
  if (accel_mps2 && accel_mps2->allFinite()) s.accel_mps2 = *accel_mps2;
  const std::size_t cap = std::max<std::size_t>(params_.capacity, 1);
  if (buffer_.size() < cap) {
    buffer_.push_back(s);
  } else {
    buffer_[next_slot_ % cap] = s;
    next_slot_ = (next_slot_ + 1) % cap;
  }
  ++since_refit_;
  const bool first = !current_ && refits_ == 0;
  if (buffer_.size() >= params_.min_samples &&
      (first ? since_refit_ >= params_.min_samples || buffer_.size() == params_.min_samples
             : since_refit_ >= params_.refit_interval)) {
    return refit(time_ns);
  }
  return Event::kKept;
}

double OnlineCalibrator::aged_score(std::int64_t now_ns) const {
  if (!current_) return std::numeric_limits<double>::infinity();
  const double age_s = std::max(0.0, static_cast<double>(now_ns - current_->accepted_ns) * 1e-9);
  return current_->fit.metrics.heading_uncertainty_deg * std::exp(age_s / params_.aging_time_s);
}

OnlineCalibrator::Event OnlineCalibrator::refit(std::int64_t now_ns) {
  since_refit_ = 0;
  ++refits_;
  std::vector<Eigen::Vector3d> mag, acc;
  bool any_accel = false;
  for (const auto& s : buffer_) {
    mag.push_back(s.mag_uT);
    acc.push_back(s.accel_mps2);
    any_accel = any_accel || s.accel_mps2.allFinite();
  }
  FitResult r = EllipsoidFit(params_.fit).fit(mag, any_accel ? acc : std::vector<Eigen::Vector3d>{});
  last_reason_ = r.reason;
  if (!r.accepted()) {
    ++rejected_;
    return Event::kRefitKept;
  }
  if (!current_ || r.metrics.heading_uncertainty_deg < aged_score(now_ns)) {
    current_ = Current{std::move(r), now_ns};
    ++accepted_;
    return Event::kAccepted;
  }
  return Event::kRefitKept;
}

OnlineCalibrator::Progress OnlineCalibrator::progress() const {
  Progress p;
  p.fed = fed_;
  p.samples = buffer_.size();
  p.calibrated = current_.has_value();
  p.refits = refits_;
  p.accepted = accepted_;
  p.rejected = rejected_;
  p.last_reason = last_reason_;
  std::vector<Eigen::Vector3d> dirs;
  if (current_) {
    p.fit_error_pct = current_->fit.metrics.fit_error_pct;
    p.heading_uncertainty_deg = current_->fit.metrics.heading_uncertainty_deg;
    for (const auto& s : buffer_) dirs.push_back(current_->fit.calibration.apply(s.mag_uT));
  } else if (!buffer_.empty()) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& s : buffer_) mean += s.mag_uT;
    mean /= static_cast<double>(buffer_.size());
    for (const auto& s : buffer_) dirs.push_back(s.mag_uT - mean);
  }
  p.coverage_pct = coverage_percent(dirs);
  return p;
}

void OnlineCalibrator::reset() { *this = OnlineCalibrator(params_); }

std::string OnlineCalibrator::to_json() const {
  json j;
  j["format"] = "ecompass-online-calibrator";
  j["version"] = 1;
  json samples = json::array();
  for (const auto& s : buffer_) {
    samples.push_back({{"t_ns", s.time_ns}, {"mag_uT", vec(s.mag_uT)}, {"accel_mps2", vec(s.accel_mps2)}});
  }
  j["samples"] = samples;
  j["next_slot"] = next_slot_;
  j["since_refit"] = since_refit_;
  j["fed"] = fed_;
  j["refits"] = refits_;
  j["accepted"] = accepted_;
  j["rejected"] = rejected_;
  j["last_reason"] = last_reason_;
  if (current_) {
    const FitResult& f = current_->fit;
    json c;
    c["accepted_ns"] = current_->accepted_ns;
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
    j["current"] = c;
  } else {
    j["current"] = nullptr;
  }
  return j.dump();
}

std::optional<OnlineCalibrator> OnlineCalibrator::from_json(const std::string& text, const Params& params,
                                                            std::string& error) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    error = "calibrator state is not valid JSON";
    return std::nullopt;
  }
  try {
    if (!j.is_object() || read_str(j, "format") != "ecompass-online-calibrator") {
      error = "calibrator state: not an ecompass online calibrator state (key 'format')";
      return std::nullopt;
    }
    if (j.value("version", 0) != 1) {
      error = "calibrator state: unsupported version (key 'version')";
      return std::nullopt;
    }
    OnlineCalibrator oc(params);
    const json& samples = j.at("samples");
    if (!samples.is_array()) {
      error = "calibrator state: key 'samples' is not an array";
      return std::nullopt;
    }
    const std::size_t cap = std::max<std::size_t>(params.capacity, 1);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const json& s = samples[i];
      Sample smp;
      if (!s.is_object() || !s.contains("t_ns") || !s["t_ns"].is_number_integer() ||
          !read_vec(s.value("mag_uT", json()), smp.mag_uT)) {
        error = "calibrator state: sample " + std::to_string(i) + " is malformed";
        return std::nullopt;
      }
      smp.time_ns = s["t_ns"].get<std::int64_t>();
      const json acc = s.value("accel_mps2", json());
      if (!acc.is_null() && !read_vec(acc, smp.accel_mps2)) {
        error = "calibrator state: sample " + std::to_string(i) + " has a malformed accel_mps2";
        return std::nullopt;
      }
      oc.buffer_.push_back(smp);
    }
    // A smaller capacity than the saved state's keeps the newest samples.
    if (oc.buffer_.size() > cap) oc.buffer_.erase(oc.buffer_.begin(), oc.buffer_.end() - static_cast<long>(cap));
    oc.next_slot_ = j.at("next_slot").get<std::size_t>() % cap;
    oc.since_refit_ = j.at("since_refit").get<std::size_t>();
    oc.fed_ = j.at("fed").get<std::size_t>();
    oc.refits_ = j.at("refits").get<std::size_t>();
    oc.accepted_ = j.at("accepted").get<std::size_t>();
    oc.rejected_ = j.at("rejected").get<std::size_t>();
    oc.last_reason_ = read_str(j, "last_reason");
    const json& c = j.at("current");
    if (!c.is_null()) {
      Current cur;
      FitResult& f = cur.fit;
      bool ok = c.is_object() && read_vec(c.value("hard_iron_uT", json()), f.calibration.hard_iron_uT);
      const json rows = ok ? c.value("soft_iron", json()) : json();
      ok = ok && rows.is_array() && rows.size() == 3;
      for (std::size_t r = 0; ok && r < 3; ++r) {
        Eigen::Vector3d row;
        ok = read_vec(rows[r], row);
        if (ok) f.calibration.soft_iron.row(static_cast<int>(r)) = row.transpose();
      }
      f.calibration.field_uT = ok ? read_num(c, "field_uT") : std::numeric_limits<double>::quiet_NaN();
      ok = ok && f.calibration.field_uT > 0.0 && std::abs(f.calibration.soft_iron.determinant()) > 1e-12;
      Model m = Model::kAuto;
      ok = ok && parse_model(read_str(c, "model"), m) && m != Model::kAuto;
      const double sigma = ok ? read_num(c, "heading_uncertainty_deg") : std::numeric_limits<double>::quiet_NaN();
      ok = ok && sigma >= 0.0 && c.contains("accepted_ns") && c["accepted_ns"].is_number_integer();
      if (!ok) {
        error = "calibrator state: key 'current' is malformed";
        return std::nullopt;
      }
      f.model = m;
      f.rejection = Rejection::kNone;
      f.quality = read_str(c, "quality") == "good" ? Quality::kGood : Quality::kPoor;
      f.reason = read_str(c, "reason");
      f.hint = read_str(c, "hint");
      f.metrics.samples = c.value("samples", std::size_t{0});
      f.metrics.field_uT = f.calibration.field_uT;
      f.metrics.dip_deg = read_num(c, "dip_deg");
      f.metrics.fit_error_pct = read_num(c, "fit_error_pct");
      f.metrics.coverage_pct = read_num(c, "coverage_pct");
      f.metrics.heading_uncertainty_deg = sigma;
      f.metrics.condition_number = read_num(c, "condition_number");
      cur.accepted_ns = c["accepted_ns"].get<std::int64_t>();
      oc.current_ = std::move(cur);
    }
    return oc;
  } catch (const json::exception& e) {
    error = std::string("calibrator state: missing or malformed key (") + e.what() + ")";
    return std::nullopt;
  }
}

}  // namespace ecompass::calibration
