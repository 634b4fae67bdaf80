#!/bin/sh
# flood_can.sh ECOMPASS CAN_FLOOD: the reader under a flood of foreign frames on a live bus (issue
# 14, "Faults and soak"), run inside the VM (run_in_vm.sh) on the classic-only vcan1, with
# can-utils' candump as the independent witness of the bus.
#
#   `ecompass sim --can vcan1` (the module: mag, accel, gyro at 25 Hz each) and `can_flood`
#   (random 11- and 29-bit ids other than the module's, random lengths 0..8, random payloads, one
#   in 16 a remote frame, FLOOD_CAN_RATE frames/s) on the same bus at the same time ->
#   `ecompass reader --can vcan1` -> `ecompass echo ecompass/raw/mag`; `ecompass status` reads the
#   reader's counters after the bus went quiet. Hostile frames on the module's own ids as well:
#   HOSTILE_N accelerometer frames too short (2 bytes, during the flood) and HOSTILE_N copies of
#   the module's last gyroscope frame with one bit flipped (CRC-8 catches every single-bit error).
#   Asserted:
#     * both senders sent every frame, and candump saw every one of them (sim + flood);
#     * the reader survived (running at the end, then exits 0 on SIGINT);
#     * its counters account for every frame candump saw: frames = can_frames = candump's count,
#       frames_decoded = the module's frames, unknown_id + non_data = the flood's frames,
#       dlc_too_short = crc_errors = HOSTILE_N, counter_repeated = counter_stale = kernel_drops = 0;
#     * the valid stream did not stall: every magnetometer frame candump saw became a raw sample,
#       stamped with that frame's kernel receive time, seq without gaps.
#
# The deploy/ and tests/vm/ directories must be visible at their build-time paths (run_in_vm.sh
# --share): the DBC, mapping and QoS profiles; guest_lib.sh.
# Exit 0 pass, 1 fail (the reason is printed first, then the logs of the programs).
set -u
E=${1:?usage: flood_can.sh /path/to/ecompass /path/to/can_flood}
FLOOD=${2:?usage: flood_can.sh /path/to/ecompass /path/to/can_flood}
IFACE=vcan1
SIM_S=${FLOOD_CAN_SIM_S:-12}            # s of module frames
# Foreign frames/s asked for (8,000/s is 100 % of 1 Mbit/s); can_flood catches up when late, so a
# slow guest sends as fast as it can: 1,600-2,100/s measured under TCG on a loaded 2-core host.
FLOOD_RATE=${FLOOD_CAN_RATE:-4000}
RATES="--accel-rate 25 --gyro-rate 25 --mag-rate 25"   # the module: 75 frames/s
MODULE_IDS=110,111,112                  # ECOMPASS_MAG/ACCEL/GYRO in deploy/can/ecompass_module_classic.dbc
MAG_ID=110
HOSTILE_N=20                            # short frames, and frames with a bad CRC, each
W=$(mktemp -d /tmp/flood_can.XXXXXX) || exit 1
export ECOMPASS_LOOPBACK=1 XDG_STATE_HOME=$W/state
cd "$W" || exit 1

TEST_NAME=vm_flood_can
. "$(dirname "$0")/guest_lib.sh"
fail() {
  echo "vm_flood_can: FAIL: $*"
  stop_all
  show "$W"/*.txt
  exit 1
}
# counter NAME: the reader's counter NAME from status.txt (`ecompass status`: NAME=VALUE).
counter() {
  v=$(grep '^reader' status.txt | tr ' ' '\n' | sed -n "s/^$1=\([0-9][0-9]*\)$/\1/p" | head -n 1)
  [ -n "$v" ] || fail "no counter $1 in the reader's status"
  echo "$v"
}
[ -x "$E" ] || fail "$E is not an executable"
[ -x "$FLOOD" ] || fail "$FLOOD is not an executable"
[ -d /sys/class/net/$IFACE ] || fail "no $IFACE in this guest"

bound=$((SIM_S + 40))                   # every component stops by itself at the latest after this
candump -L -r 8388608 "$IFACE" >candump.log 2>candump_err.txt & pids="$pids $!"
"$E" echo ecompass/raw/mag --csv --duration $bound >raw_mag.csv 2>echo_raw.txt & echo_raw=$!
"$E" reader --can "$IFACE" --duration $bound >reader.txt 2>&1 & reader=$!
pids="$pids $echo_raw $reader"
sleep 4                                 # participants start and discover each other (TCG: slow)
note "flood of $((FLOOD_RATE * SIM_S)) frames paced at up to $FLOOD_RATE/s beside sim --can $IFACE (75 frames/s, $SIM_S s)"
"$FLOOD" --interface "$IFACE" --rate "$FLOOD_RATE" --duration "$SIM_S" --seed 14 --exclude $MODULE_IDS \
  >flood.txt 2>&1 & flood=$!
( sleep 2; i=0; while [ $i -lt $HOSTILE_N ]; do cansend "$IFACE" 111#0102 || exit 1; i=$((i + 1)); done ) &
short=$!
"$E" sim --can "$IFACE" --scenario turntable --duration "$SIM_S" --seed 5 $RATES >sim_live.txt 2>&1
sim_rc=$?
wait "$short" || fail "cansend of the short frames failed"
# The module's last gyroscope frame with the lowest bit of its first byte flipped.
last=$(grep " $IFACE 112#" candump.log | tail -n 1 | sed 's/.*#//')
[ ${#last} -eq 16 ] || fail "no 8-byte gyroscope frame on the bus to corrupt (got '$last')"
bad=$(printf '%02X' $(( 0x$(echo "$last" | cut -c1-2) ^ 1 )))$(echo "$last" | cut -c3-)
i=0; while [ $i -lt $HOSTILE_N ]; do cansend "$IFACE" "112#$bad" || fail "cansend 112#$bad failed"; i=$((i + 1)); done
wait_for "$flood" 30 || fail "can_flood still running 30 s after the simulator ended"
flood_rc=$wait_rc
note "sim: $(tail -n 1 sim_live.txt)"
note "$(tail -n 1 flood.txt)"
[ $sim_rc -eq 0 ] || fail "ecompass sim --can $IFACE exited $sim_rc"
[ $flood_rc -eq 0 ] || fail "can_flood exited $flood_rc"
kill -0 "$reader" 2>/dev/null || fail "the reader died during the flood"
sleep 3                                 # the reader's next status report covers every frame
"$E" status --wait 4 >status.txt 2>status_err.txt || fail "ecompass status exited $?"
kill -INT "$echo_raw" 2>/dev/null
wait_for "$echo_raw" 10 || fail "echo ecompass/raw/mag did not stop within 10 s of SIGINT"
kill -INT "$reader" 2>/dev/null
wait_for "$reader" 20 || fail "the reader did not stop within 20 s of SIGINT"
[ "$wait_rc" -eq 0 ] || fail "the reader exited $wait_rc"
sleep 0.3
stop_all

# The bus: every frame both senders sent, seen by candump.
sent=$(sed -n 's/.* \([0-9][0-9]*\) frames (classic CAN) to .*/\1/p' sim_live.txt)
[ -n "$sent" ] || fail "no frame count in sim_live.txt"
grep -q ', 0 send failures' sim_live.txt || fail "sim reported send failures"
flooded=$(sed -n 's/^can_flood: \([0-9][0-9]*\) frames sent.*/\1/p' flood.txt)
[ -n "$flooded" ] || fail "no frame count in flood.txt"
on_bus=$(grep -c " $IFACE " candump.log)
module_on_bus=$(grep -c -E " $IFACE (110|111|112)#" candump.log)
mag_on_bus=$(grep -c " $IFACE $MAG_ID#" candump.log)
note "bus: sim sent $sent, can_flood $flooded; candump received $on_bus ($module_on_bus of the module's ids)"
hostile=$((2 * HOSTILE_N))
[ "$on_bus" -eq $((sent + flooded + hostile)) ] ||
  fail "candump received $on_bus frames, sim, can_flood and cansend sent $((sent + flooded + hostile))"
[ "$module_on_bus" -eq $((sent + hostile)) ] ||
  fail "candump saw $module_on_bus frames of the module's ids, sim and cansend sent $((sent + hostile))"

# The reader's counters account for every frame.
grep '^reader' status.txt >/dev/null || fail "ecompass status showed no reader"
note "reader status: $(grep '^reader' status.txt)"
frames=$(counter frames); can_frames=$(counter can_frames); decoded=$(counter frames_decoded)
unknown=$(counter unknown_id); non_data=$(counter non_data)
[ "$frames" -eq "$on_bus" ] || fail "reader counted frames=$frames, candump saw $on_bus"
[ "$can_frames" -eq "$on_bus" ] || fail "reader's socket counted can_frames=$can_frames, candump saw $on_bus"
[ "$decoded" -eq "$sent" ] || fail "reader decoded $decoded frames, the module sent $sent"
[ $((unknown + non_data)) -eq "$flooded" ] || fail "reader counted unknown_id=$unknown + non_data=$non_data, the flood was $flooded frames"
for c in dlc_too_short crc_errors; do
  [ "$(counter $c)" -eq $HOSTILE_N ] || fail "reader counted $c=$(counter $c), cansend sent $HOSTILE_N such frames"
done
for c in counter_repeated counter_stale kernel_drops; do
  [ "$(counter $c)" -eq 0 ] || fail "reader counted $c=$(counter $c) (expected 0)"
done
grep -q "stopped: $on_bus frames" reader.txt || fail "the reader's closing line does not count $on_bus frames"

# The valid stream: every magnetometer frame a raw sample with its kernel stamp, seq without gaps.
check_raw_mag candump.log raw_mag.csv "$MAG_ID" 1 || fail "raw magnetometer samples (see the line above)"
[ "$mag_on_bus" -gt 0 ] || fail "no magnetometer frame on the bus"
note "reader counted every frame: $frames = $decoded decoded + $unknown unknown_id + $non_data non_data + $hostile rejected (dlc_too_short, crc_errors)"
echo "vm_flood_can: PASS"
