// The online calibrator's state on disk (used by the calibrator component): JSON written
// atomically (temporary file, fsync, rename), so a crash leaves the old state or the new.
#pragma once

#include <string>

#include "ecompass/calibration/online_calibrator.hpp"

namespace ecompass::cli {

// Writes `calibrator.to_json()` to `path` atomically. Returns an error message or empty.
std::string save_calibrator_state(const std::string& path, const calibration::OnlineCalibrator& calibrator);

// Loads the state at `path`. Never throws and always returns a usable calibrator: when the file
// is missing, unreadable or corrupt it returns a fresh one (clean start) and sets `message` to a
// one-line explanation naming the path ("...: no saved state, starting clean"); on success
// `message` is empty.
calibration::OnlineCalibrator load_calibrator_state(const std::string& path,
                                                    const calibration::OnlineCalibrator::Params& params,
                                                    std::string& message);

}  // namespace ecompass::cli
