// The error every DDS set-up step throws.
#pragma once

#include <stdexcept>

namespace ecompass::dds {

// Thrown when a DDS entity cannot be created or enabled; the message names the entity and the step.
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace ecompass::dds
