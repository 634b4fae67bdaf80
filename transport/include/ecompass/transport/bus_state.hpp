// CAN error frames (CAN_ERR_FLAG, <linux/can/error.h>) turned into bus-state events, and the
// receiver's own connection events (interface down / back). Pure functions: unit-tested with
// hand-made error frames; SocketCanReceiver feeds them from the kernel.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ecompass/transport/can_frame.hpp"

namespace ecompass::transport {

enum class BusEventKind {
  kErrorWarning,        // controller: tx or rx error counter >= 96 (CAN_ERR_CRTL_*_WARNING)
  kErrorPassive,        // controller: error counter >= 128 (CAN_ERR_CRTL_*_PASSIVE)
  kErrorActive,         // controller back to error-active (CAN_ERR_CRTL_ACTIVE)
  kBusOff,              // CAN_ERR_BUSOFF
  kRestarted,           // controller restarted after bus-off (CAN_ERR_RESTARTED)
  kControllerOverflow,  // rx/tx buffer overflow in the controller (CAN_ERR_CRTL_*_OVERFLOW)
  kProtocolError,       // bus error: protocol violation (CAN_ERR_PROT) or CAN_ERR_BUSERROR
  kNoAck,               // no acknowledge on transmission (CAN_ERR_ACK)
  kTransceiverError,    // CAN_ERR_TRX
  kLostArbitration,     // CAN_ERR_LOSTARB
  kTxTimeout,           // CAN_ERR_TX_TIMEOUT
  kInterfaceDown,       // the receiver saw ENETDOWN/ENODEV (not from an error frame)
  kInterfaceUp,         // the receiver is bound again after kInterfaceDown
  kKernelDrops,         // the socket's receive queue overflowed (SO_RXQ_OVFL count grew)
};
const char* to_string(BusEventKind kind);

struct BusEvent {
  BusEventKind kind = BusEventKind::kProtocolError;
  std::int64_t stamp_ns = 0;
  std::uint32_t error_class = 0;  // the error frame's class bits (CAN_ERR_* of the id)
  // Error counters when the frame carries them (CAN_ERR_CNT), else -1.
  int tx_errors = -1;
  int rx_errors = -1;
  std::uint64_t count = 0;  // kKernelDrops: frames dropped since the previous event
};

// Events described by one error frame (frame.error set; id = class bits, data per error.h).
// Several may result from one frame (e.g. bus-off with tx-passive). A non-error frame gives none.
std::vector<BusEvent> decode_error_frame(const CanFrame& frame);

// The controller state implied by the events seen so far.
enum class BusState { kErrorActive, kErrorWarning, kErrorPassive, kBusOff, kInterfaceDown };
const char* to_string(BusState state);

class BusStateTracker {
 public:
  // Applies an event; returns true when the state changed.
  bool apply(const BusEvent& event);
  BusState state() const { return state_; }

 private:
  BusState state_ = BusState::kErrorActive;
};

}  // namespace ecompass::transport
