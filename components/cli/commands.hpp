// Registration functions of every `ecompass` subcommand, one per source file in components/cli/.
#pragma once

#include "command.hpp"

namespace ecompass::cli {

// Add new subcommands here and call them from main.cpp.
void add_sim_command(CLI::App& app, Command& command);
void add_echo_command(CLI::App& app, Command& command);
void add_status_command(CLI::App& app, Command& command);
void add_reader_command(CLI::App& app, Command& command);
void add_calibrator_command(CLI::App& app, Command& command);
void add_fusion_command(CLI::App& app, Command& command);
void add_demo_command(CLI::App& app, Command& command);
void add_fuse_command(CLI::App& app, Command& command);
void add_decode_command(CLI::App& app, Command& command);
void add_calibrate_command(CLI::App& app, Command& command);
}  // namespace ecompass::cli
