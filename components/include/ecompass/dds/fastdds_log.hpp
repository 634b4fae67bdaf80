// Fast DDS's own log messages through the process's spdlog logger.
//
// Why: Fast DDS prints its errors and warnings to stdout itself, always with terminal colour
// codes and in a format of its own, whatever --log-level says. A pipe or a log file then got
// escape codes mixed into the component's lines (seen: `ecompass demo | ...` printed Fast DDS's
// "Error when restarting liveliness timer" from a writer being torn down at exit, in colour),
// and `--log-level off` did not silence it. Routed through spdlog, a Fast DDS message is one of
// the component's log lines: the same pattern, the same level filter, colour only on a terminal.
#pragma once

#include <spdlog/common.h>

namespace ecompass::dds {

// Replaces Fast DDS's log consumers by one that writes each entry to the spdlog default logger
// of the time of the call (Fast DDS Error -> error, Warning -> warn, Info -> info, "Fast DDS
// CATEGORY: message"). Fast DDS's verbosity: everything it logs at debug or trace, otherwise its
// default, errors only (its warnings are mostly about defaults taken). Call after the spdlog
// logger is configured.
void route_fastdds_log_to_spdlog(spdlog::level::level_enum level);

}  // namespace ecompass::dds
