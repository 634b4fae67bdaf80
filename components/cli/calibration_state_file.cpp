#include "calibration_state_file.hpp"

#include <filesystem>
#include <system_error>

#include "atomic_file.hpp"

namespace ecompass::cli {

std::string save_calibrator_state(const std::string& path, const calibration::OnlineCalibrator& calibrator) {
  return write_file_atomically(path, calibrator.to_json() + "\n");
}

calibration::OnlineCalibrator load_calibrator_state(const std::string& path,
                                                    const calibration::OnlineCalibrator::Params& params,
                                                    std::string& message) {
  message.clear();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    message = path + ": no saved calibrator state, starting clean";
    return calibration::OnlineCalibrator(params);
  }
  std::string text, error;
  if (!read_file(path, text, error)) {
    message = error + "; starting clean";
    return calibration::OnlineCalibrator(params);
  }
  auto loaded = calibration::OnlineCalibrator::from_json(text, params, error);
  if (!loaded) {
    message = path + ": " + error + "; starting clean";
    return calibration::OnlineCalibrator(params);
  }
  return std::move(*loaded);
}

}  // namespace ecompass::cli
