// `ecompass`: the single entry point of eCompass-DDS. Every tool and component is a subcommand.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "commands.hpp"
#include "ecompass/component/common_options.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/yaml_config.hpp"
#include "ecompass/decimal_number.hpp"
#include "ecompass/version.hpp"

int main(int argc, char** argv) {
  using namespace ecompass::cli;
  CLI::App app{"eCompass-DDS: a tilt-compensated electronic compass as DDS middleware"};
  app.set_version_flag("--version", std::string("ecompass ") + ecompass::kVersion);
  app.require_subcommand(0, 1);

  Command command;
  // Subcommands register here (see commands.hpp).
  add_sim_command(app, command);
  add_echo_command(app, command);
  add_status_command(app, command);
  add_reader_command(app, command);
  add_calibrator_command(app, command);
  add_fusion_command(app, command);
  add_demo_command(app, command);
  add_fuse_command(app, command);
  add_decode_command(app, command);
  add_calibrate_command(app, command);
  ecompass::component::check_every_option(app);

  try {
    app.parse(argc, argv);
    // A component's --config file, applied to the selected subcommand (yaml_config.hpp says why
    // not by CLI11 itself); flags given on the command line keep precedence.
    for (CLI::App* sub : app.get_subcommands()) {
      ecompass::component::apply_yaml_config(*sub);
      if (const auto error = ecompass::component::common_options_error(*sub); !error.empty())
        return report_failure(sub->get_name().c_str(), error, kExitUsage);
      if (command.check) {
        if (const auto checked = command.check(); !checked)
          return report_failure(sub->get_name().c_str(), checked.error(), kExitUsage);
      }
      if (ecompass::component::print_config_requested(*sub)) {
        std::fputs(ecompass::component::effective_config_yaml(*sub).c_str(), stdout);
        return kExitOk;
      }
    }
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // CLI11 quotes what it did not expect whole: a message cut to a readable length instead.
    std::fprintf(stderr, "ecompass: %s\nRun with --help for more information.\n",
                 ecompass::excerpt(e.what(), 400).c_str());
    return kExitUsage;
  }
  if (!command.run) {
    std::fputs(app.help().c_str(), stdout);
    return kExitOk;
  }
  try {
    return command.run();
  } catch (const ecompass::component::UsageError& e) {
    std::fprintf(stderr, "ecompass: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ecompass: %s\n", e.what());
    return kExitFailure;
  }
}
