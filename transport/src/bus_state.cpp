#include "ecompass/transport/bus_state.hpp"

#include <linux/can/error.h>

namespace ecompass::transport {

const char* to_string(BusEventKind k) {
  switch (k) {
    case BusEventKind::kErrorWarning:
      return "error-warning";
    case BusEventKind::kErrorPassive:
      return "error-passive";
    case BusEventKind::kErrorActive:
      return "error-active";
    case BusEventKind::kBusOff:
      return "bus-off";
    case BusEventKind::kRestarted:
      return "restarted";
    case BusEventKind::kControllerOverflow:
      return "controller-overflow";
    case BusEventKind::kProtocolError:
      return "protocol-error";
    case BusEventKind::kNoAck:
      return "no-ack";
    case BusEventKind::kTransceiverError:
      return "transceiver-error";
    case BusEventKind::kLostArbitration:
      return "lost-arbitration";
    case BusEventKind::kTxTimeout:
      return "tx-timeout";
    case BusEventKind::kInterfaceDown:
      return "interface-down";
    case BusEventKind::kInterfaceUp:
      return "interface-up";
    case BusEventKind::kKernelDrops:
      return "kernel-drops";
  }
  return "?";
}

const char* to_string(BusState s) {
  switch (s) {
    case BusState::kErrorActive:
      return "error-active";
    case BusState::kErrorWarning:
      return "error-warning";
    case BusState::kErrorPassive:
      return "error-passive";
    case BusState::kBusOff:
      return "bus-off";
    case BusState::kInterfaceDown:
      return "interface-down";
  }
  return "?";
}

std::vector<BusEvent> decode_error_frame(const CanFrame& f) {
  std::vector<BusEvent> events;
  if (!f.error) return events;
  const std::uint32_t cls = f.id;
  const auto& d = f.data;
  const bool has_counters = (cls & CAN_ERR_CNT) != 0 && f.len >= 8;
  auto add = [&](BusEventKind kind) {
    BusEvent e;
    e.kind = kind;
    e.stamp_ns = f.stamp_ns;
    e.error_class = cls;
    if (has_counters) {
      e.tx_errors = d[6];
      e.rx_errors = d[7];
    }
    events.push_back(e);
  };
  if (cls & CAN_ERR_TX_TIMEOUT) add(BusEventKind::kTxTimeout);
  if (cls & CAN_ERR_LOSTARB) add(BusEventKind::kLostArbitration);
  if ((cls & CAN_ERR_CRTL) && f.len >= 2) {
    const std::uint8_t c = d[1];
    if (c & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW))
      add(BusEventKind::kControllerOverflow);
    if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
      add(BusEventKind::kErrorPassive);
    } else if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
      add(BusEventKind::kErrorWarning);
    }
    if (c & CAN_ERR_CRTL_ACTIVE) add(BusEventKind::kErrorActive);
  }
  if (cls & (CAN_ERR_PROT | CAN_ERR_BUSERROR)) add(BusEventKind::kProtocolError);
  if (cls & CAN_ERR_TRX) add(BusEventKind::kTransceiverError);
  if (cls & CAN_ERR_ACK) add(BusEventKind::kNoAck);
  if (cls & CAN_ERR_BUSOFF) add(BusEventKind::kBusOff);
  if (cls & CAN_ERR_RESTARTED) add(BusEventKind::kRestarted);
  return events;
}

bool BusStateTracker::apply(const BusEvent& e) {
  const BusState before = state_;
  switch (e.kind) {
    case BusEventKind::kErrorWarning:
      if (state_ != BusState::kBusOff) state_ = BusState::kErrorWarning;
      break;
    case BusEventKind::kErrorPassive:
      if (state_ != BusState::kBusOff) state_ = BusState::kErrorPassive;
      break;
    case BusEventKind::kErrorActive:
    case BusEventKind::kRestarted:
    case BusEventKind::kInterfaceUp:
      state_ = BusState::kErrorActive;
      break;
    case BusEventKind::kBusOff:
      state_ = BusState::kBusOff;
      break;
    case BusEventKind::kInterfaceDown:
      state_ = BusState::kInterfaceDown;
      break;
    default:
      break;
  }
  return state_ != before;
}

}  // namespace ecompass::transport
