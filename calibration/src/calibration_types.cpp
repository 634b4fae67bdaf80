#include "ecompass/calibration/calibration_types.hpp"

namespace ecompass::calibration {

const char* to_string(Model m) {
  switch (m) {
    case Model::kAuto:
      return "auto";
    case Model::kSphere:
      return "sphere";
    case Model::kDiag:
      return "diag";
    case Model::kFull:
      return "full";
  }
  return "?";
}

const char* to_string(Rejection r) {
  switch (r) {
    case Rejection::kNone:
      return "none";
    case Rejection::kTooFewSamples:
      return "too few samples";
    case Rejection::kDegenerate:
      return "degenerate";
    case Rejection::kNotEllipsoid:
      return "not an ellipsoid";
    case Rejection::kFieldOutOfRange:
      return "field strength out of range";
    case Rejection::kPoorCoverage:
      return "poor coverage";
  }
  return "?";
}

const char* to_string(Quality q) {
  switch (q) {
    case Quality::kGood:
      return "good";
    case Quality::kPoor:
      return "poor";
    case Quality::kRejected:
      return "rejected";
  }
  return "?";
}

bool parse_model(const std::string& text, Model& out) {
  for (Model m : {Model::kAuto, Model::kSphere, Model::kDiag, Model::kFull}) {
    if (text == to_string(m)) {
      out = m;
      return true;
    }
  }
  return false;
}

}  // namespace ecompass::calibration
