// The BROAD excerpts of tests/data/calibration (real sensor noise, CC BY 4.0, README there) and
// a heading comparison of two calibrations, for the calibration tests on real data.
#pragma once

#include <string>
#include <vector>

#include "calibration_sim.hpp"
#include "csv_table.hpp"

namespace ecompass::calibration::testing {

struct Recording {
  std::string name;
  std::vector<Eigen::Vector3d> mag, acc;
};

// tests/data/calibration/broad_TRIAL_frd_every20.csv; empty when missing.
inline Recording load_broad(const std::string& trial) {
  Recording r;
  r.name = "BROAD " + trial;
  const auto csv = ecompass::cli::read_csv(std::string(ECOMPASS_TEST_DATA) + "/calibration/broad_" +
                                           trial + "_frd_every20.csv");
  if (!csv) return r;
  const auto& t = *csv;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    r.mag.emplace_back(t.column("mag_x")[i], t.column("mag_y")[i], t.column("mag_z")[i]);
    r.acc.emplace_back(t.column("acc_x")[i], t.column("acc_y")[i], t.column("acc_z")[i]);
  }
  return r;
}

// RMS heading difference (deg) between calibrations `ref` and `other` over yaw 0..345 and
// roll, pitch in +-45 deg (the prediction's orientations), readings generated from `ref`.
inline double heading_rms_difference_deg(const MagCalibration& ref, const MagCalibration& other,
                                         double dip_deg) {
  const Eigen::Vector3d h_ned = field_ned(ref.field_uT, dip_deg);
  const Eigen::Matrix3d ref_inv = ref.soft_iron.inverse();
  double ss = 0.0;
  int n = 0;
  for (int yaw = 0; yaw < 360; yaw += 15) {
    for (int roll = -45; roll <= 45; roll += 15) {
      for (int pitch = -45; pitch <= 45; pitch += 15) {
        const Eigen::Vector3d h_body =
            body_to_ned(roll * kDegRad, pitch * kDegRad, yaw * kDegRad).transpose() * h_ned;
        const Eigen::Vector3d raw = ref_inv * h_body + ref.hard_iron_uT;
        const double e = std::remainder(
            tilt_compensated_heading_deg(other.apply(raw), roll * kDegRad, pitch * kDegRad) - yaw,
            360.0);
        ss += e * e;
        ++n;
      }
    }
  }
  return std::sqrt(ss / n);
}

}  // namespace ecompass::calibration::testing
