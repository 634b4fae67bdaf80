// The estimator's parameters on the command line of `ecompass fuse` and `ecompass fusion`:
// --param NAME=VALUE (repeatable, applied by fusion::apply_estimator_params) and --list-params.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "ecompass/fusion/estimator_param_names.hpp"

namespace ecompass::cli {

inline void add_param_options(CLI::App& sub, std::vector<std::string>& params) {
  sub.add_option("--param", params,
                 "NAME=VALUE: set a fusion parameter (repeatable; --list-params lists them, their "
                 "meaning and unit are at the Params members in fusion/include)");
  // Runs before required options are checked (CLI11 runs option callbacks first), as --help.
  sub.add_flag_callback(
      "--list-params",
      [] {
        std::fputs(fusion::estimator_param_table_text().c_str(), stdout);
        throw CLI::Success();
      },
      "List every --param NAME with its default and range, and exit");
}

}  // namespace ecompass::cli
