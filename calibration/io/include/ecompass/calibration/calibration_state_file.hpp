// The online calibrator's state on disk (used by the calibrator component): JSON written
// atomically (temporary file, fsync, rename, fsync of the folder), so a crash or a full disk
// leaves the old state or the new, never a mix.
#pragma once

#include <cstdint>
#include <string>

#include "ecompass/calibration/online_calibrator.hpp"
#include "ecompass/expected.hpp"

namespace ecompass::calibration {

// The state as JSON text: format, version, buffer, counters and the current calibration.
std::string calibrator_state_to_json(const OnlineCalibrator& calibrator);

// Restores a state written by calibrator_state_to_json(). Corrupt or inconsistent input
// (negative or contradictory counters, an implausible calibration, a stamp (a sample's t_ns,
// current.accepted_ns) before 1970 or after 2038-01-19T03:14:07Z (a DDS Stamp's int32 seconds))
// is an error naming what was wrong (a syntax error names its line and column); never throws.
// A stamp ahead of the host clock is taken (a computer that boots with its clock behind would
// otherwise lose its calibration at every start).
Expected<OnlineCalibrator> calibrator_state_from_json(const std::string& text,
                                                      const OnlineCalibrator::Params& params);

// Writes the state to `path` atomically. The error names the path; on error the previous file
// is unchanged. A path that exists and is not a regular file (a device such as /dev/zero, a
// folder) is refused, never replaced.
Expected<void> save_calibrator_state(const std::string& path, const OnlineCalibrator& calibrator);

// Loads the state at `path`. Never throws and always returns a usable calibrator: when the file
// is missing, unreadable, too large (at most 64 MiB are read) or corrupt it returns a fresh one
// (clean start) and sets `message` to a one-line explanation naming the path. A corrupt file is
// kept aside, renamed to PATH.corrupt-YYYYMMDDTHHMMSSZ beside it (the message names it), so the
// next save does not destroy the evidence. On success `message` is empty.
OnlineCalibrator load_calibrator_state(const std::string& path,
                                       const OnlineCalibrator::Params& params,
                                       std::string& message);

// The same read as load_calibrator_state without the clean start, for a RELOAD of a running
// calibrator, which must not replace what runs by nothing: the error names the path and why
// (missing, unreadable, not a regular file, too large, corrupt: then kept aside as above, the
// message says where). Never throws.
Expected<OnlineCalibrator> read_calibrator_state(const std::string& path,
                                                 const OnlineCalibrator::Params& params);

// Before a RESET replaces the state at `path`: copies it to PATH.before-reset (written
// atomically; an older copy there is replaced), so that it can be restored by hand. Returns the
// copy's path, empty when there is no state file (or it is not a regular file, which a save
// never replaces), or why the copy could not be made.
Expected<std::string> keep_state_before_reset(const std::string& path);

}  // namespace ecompass::calibration
