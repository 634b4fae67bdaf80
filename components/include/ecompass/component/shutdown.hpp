// SIGINT/SIGTERM turn into a stop request that every component's run loop polls, so state is
// flushed and DDS entities are deleted in order instead of dying mid-write.
#pragma once

#include <chrono>

namespace ecompass::component {

// Installs the handlers (idempotent). A second signal while stopping exits at once.
void install_shutdown_handlers();
bool shutdown_requested();
void request_shutdown();
// Sleeps up to `d`, returning early (true) when a stop was requested.
bool wait_for_shutdown(std::chrono::nanoseconds d);

}  // namespace ecompass::component
