// Registration functions of every `ecompass` subcommand, one per source file in components/cli/.
#pragma once

#include "command.hpp"

namespace ecompass::cli {

// Add new subcommands here and call them from main.cpp.
}  // namespace ecompass::cli
