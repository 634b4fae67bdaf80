#!/bin/sh
# pipeline_can.sh ECOMPASS: the product's live SocketCAN path, run inside the VM (run_in_vm.sh) on
# the classic-only vcan1, with can-utils' candump as the independent witness of the bus.
#
#   A. `ecompass sim --can vcan1` (turntable, paced live) -> vcan1 -> candump counts every frame;
#      `ecompass reader --can vcan1` (default deploy/can DBC + mapping) -> `ecompass calibrator`
#      (a fixed calibration fitted here from an offline tumble of the same simulated module) ->
#      `ecompass fusion` -> `ecompass echo ecompass/raw/mag` and `ecompass echo ecompass/heading`.
#      Asserted: sim sent 75 frames/s with no send failure and candump saw every one of them; the
#      raw magnetometer samples carry the kernel receive timestamp (each stamp, to the microsecond,
#      is the stamp candump got from the kernel for a frame of the magnetometer's CAN id; the
#      sender's own clock is not on the bus), in order, seq without gaps, |field| 15..150 uT;
#      headings arrive (>= 25/s of run), none uncalibrated or NaN, >= 2 s of them past
#      initialization and not stale, and those follow the simulator's truth (nearest truth row by
#      stamp: RMS < 3 deg) over a heading range > 20 deg (the turntable turns).
#   B. `ecompass demo --can vcan1 --duration S` while sim feeds vcan1: exits 0, >= 50 headings
#      received, and its reader child reported reading SocketCAN vcan1.
#   C. The CAN FD variant on the FD-capable vcan0: `sim --can vcan0 --fd` (64-byte frames, all
#      three sensors in one) -> candump saw every FD frame -> `reader --can vcan0 --fd` -> echo
#      ecompass/raw/accel: >= 100 samples, |a| near g, seq without gaps.
#
# The deploy/ and tests/vm/ directories must be visible at their build-time paths (run_in_vm.sh
# --share), for the DBC, mapping and QoS profiles, and guest_lib.sh. Rates are low and durations
# short: the guest is TCG-emulated.
# Exit 0 pass, 1 fail (the reason is printed first, then the logs of the programs).
set -u
E=${1:?usage: pipeline_can.sh /path/to/ecompass}
IFACE=vcan1
SIM_S=${PIPELINE_CAN_SIM_S:-14}         # phase A simulated run, s
DEMO_S=${PIPELINE_CAN_DEMO_S:-14}       # phase B demo bound, s
RATES="--accel-rate 25 --gyro-rate 25 --mag-rate 25"   # 75 frames/s, 75 headings/s
MAG_ID=110                              # ECOMPASS_MAG, BO_ 272 in deploy/can/ecompass_module_classic.dbc
RAW_N=40                                # raw magnetometer samples echo must print
HEADING_N=$((SIM_S * 25))               # headings echo must print: a third of the 75 time steps/s
MIN_SCORED=150                          # of them past initialization: 2 s
W=$(mktemp -d /tmp/pipeline_can.XXXXXX) || exit 1
export ECOMPASS_LOOPBACK=1 XDG_STATE_HOME=$W/state
cd "$W" || exit 1

TEST_NAME=vm_pipeline_can
. "$(dirname "$0")/guest_lib.sh"
# PIPELINE_CAN_KEEP=DIR: copy the work files there at the end (with run_in_vm.sh --out DIR).
keep() {
  [ -n "${PIPELINE_CAN_KEEP:-}" ] || return 0
  cp "$W"/* "$PIPELINE_CAN_KEEP"/ 2>/dev/null
  for d in /tmp/ecompass-demo-*; do [ -d "$d" ] && cp "$d"/* "$PIPELINE_CAN_KEEP"/ 2>/dev/null; done
}
fail() {
  echo "vm_pipeline_can: FAIL: $*"
  stop_all
  keep
  show "$W"/*.txt
  for d in /tmp/ecompass-demo-*; do [ -d "$d" ] && show "$d"/*.log; done
  exit 1
}
# echo_done PID CSV N TOPIC: that echo printed its N samples and exited 0 once the bus went quiet.
echo_done() {
  wait_for "$1" 15 || fail "echo $4 printed $(($(wc -l <"$2") - 1)) of $3 samples within 15 s after the bus went quiet"
  [ "$wait_rc" -eq 0 ] || fail "echo $4 exited $wait_rc"
}
# interrupt PID SECONDS WHAT: SIGINT, then it must exit 0 within SECONDS.
interrupt() {
  kill -INT "$1" 2>/dev/null
  wait_for "$1" "$2" || fail "$3 did not stop within $2 s of SIGINT"
  [ "$wait_rc" -eq 0 ] || fail "$3 exited $wait_rc"
}
# check_bus SIM_LOG KIND CANDUMP_LOG PATTERN: the frame count of sim's summary ("N frames (KIND)
# to"), no send failure, and candump saw exactly that many frames; leaves $sent and $on_bus.
check_bus() {
  sent=$(sed -n "s/.* \([0-9][0-9]*\) frames ($2) to .*/\1/p" "$1")
  [ -n "$sent" ] || fail "no frame count in $1"
  grep -q ', 0 send failures' "$1" || fail "$1: sim reported send failures"
  on_bus=$(grep -c "$4" "$3")
  note "bus ($2): sim sent $sent frames, candump received $on_bus"
  [ "$on_bus" -eq "$sent" ] || fail "candump received $on_bus frames ($2), sim sent $sent"
}
[ -x "$E" ] || fail "$E is not an executable"
[ -d /sys/class/net/$IFACE ] || fail "no $IFACE in this guest"

# ---- A0. A fixed calibration for the simulated module (same hard and soft iron as any sim run):
# offline tumble -> decode -> calibrate, as a user would with a recording.
"$E" sim --scenario tumble --duration 20 --seed 3 $RATES --output tumble.log >sim_tumble.txt 2>&1 ||
  fail "ecompass sim --output (offline tumble) exited $?"
"$E" decode --input tumble.log --output tumble.csv >decode.txt 2>&1 || fail "ecompass decode exited $?"
"$E" calibrate --input tumble.csv --output cal.json >calibrate.txt 2>&1 || fail "ecompass calibrate exited $? (poor fit?)"
note "fixed calibration: $(tail -n 1 calibrate.txt)"

# ---- A. Live bus -> reader -> calibrator -> fusion -> echo -----------------------------------
bound=$((SIM_S + 25))                   # every component stops by itself at the latest after this
candump -L "$IFACE" >candump.log 2>candump_err.txt & pids="$pids $!"
"$E" calibrator --calibration cal.json --state cal_state.json --duration $bound >calibrator.txt 2>&1 & pids="$pids $!"
# A TCG guest on a loaded host stalls for seconds, and then the default 0.5 s alignment hold
# drops the late magnetometer samples (the heading sigma grows back over the INITIALIZING
# threshold): hold longer, as tests/integration/pipeline_test does on a loaded CI host.
"$E" fusion --filter ekf --align-window 3 --stale-after 3 --duration $bound >fusion.txt 2>&1 & pids="$pids $!"
"$E" echo ecompass/raw/mag --csv --samples $RAW_N --duration $bound >raw_mag.csv 2>echo_raw.txt & echo_raw=$!
"$E" echo ecompass/heading --csv --duration $bound >heading.csv 2>echo_heading.txt & echo_heading=$!
"$E" reader --can "$IFACE" --duration $bound >reader.txt 2>&1 & reader=$!
pids="$pids $echo_raw $echo_heading $reader"
sleep 4                                 # participants start and discover each other (TCG: slow)
note "started candump, calibrator, fusion, reader, 2x echo; sim --can $IFACE for $SIM_S s"
"$E" sim --can "$IFACE" --scenario turntable --pitch-deg 10 --roll-deg -5 --duration "$SIM_S" \
     --seed 5 $RATES --truth truth.csv >sim_live.txt 2>&1
sim_rc=$?
note "sim: $(tail -n 1 sim_live.txt)"
[ $sim_rc -eq 0 ] || fail "ecompass sim --can $IFACE exited $sim_rc"
echo_done "$echo_raw" raw_mag.csv $RAW_N ecompass/raw/mag
sleep 2                                 # the last headings reach echo
interrupt "$echo_heading" 10 "echo ecompass/heading"
interrupt "$reader" 20 "ecompass reader --can $IFACE"
sleep 0.3
stop_all

# Every frame the simulator sent is on the bus.
check_bus sim_live.txt "classic CAN" candump.log " $IFACE "
[ "$sent" -ge $((SIM_S * 75)) ] || fail "sim sent only $sent frames in $SIM_S s (expected 75 per s)"

# Raw magnetometer samples: kernel timestamps (matched to candump's), order, seq, magnitude.
check_raw_mag candump.log raw_mag.csv "$MAG_ID" 0 || fail "raw magnetometer samples (see the line above)"
raw_rows=$(($(wc -l <raw_mag.csv) - 1))
[ "$raw_rows" -ge "$RAW_N" ] || fail "echo printed $raw_rows raw magnetometer samples, expected $RAW_N"

# Headings: calibrated, not stale, following the truth. The heading's stamp is the frames' kernel
# receive time, within milliseconds of the simulator's send time (its truth t_epoch_s).
awk -F, -v min_scored=$MIN_SCORED '
  function root(v,  r, i) { if (v <= 0) return 0; r = v > 1 ? v : 1; for (i = 0; i < 60; i++) r = (r + v / r) / 2; return r }
  function wrap(d) { while (d > 180) d -= 360; while (d <= -180) d += 360; return d }
  FNR == 1 { for (i = 1; i <= NF; i++) c[FILENAME, $i] = i; next }
  FNR == NR { tt[++nt] = $(c[FILENAME, "t_epoch_s"]) + 0; th[nt] = $(c[FILENAME, "mag_heading_deg"]) + 0; next }
  {
    n++
    fl = $(c[FILENAME, "status_flags"]) + 0
    hd = $(c[FILENAME, "magnetic_heading_deg"])
    if (hd == "nan" || hd == "-nan") { nan++; next }
    if (int(fl / 32) % 2) { stale++; next }             # HEADING_FLAG_STALE_INPUT
    if (int(fl / 16) % 2) { uncal++; next }             # HEADING_FLAG_UNCALIBRATED
    if (fl % 2) { init++; next }                        # HEADING_FLAG_INITIALIZING
    t = $(c[FILENAME, "stamp_s"]) + 0
    while (j < nt && tt[j + 1] <= t) j++                # headings come in time order
    if (j < 1 || j >= nt) { outside++; next }
    k = (t - tt[j] < tt[j + 1] - t) ? j : j + 1
    e = wrap(hd - th[k]); se += e * e; scored++
    if (e < 0) e = -e
    if (e > worst) worst = e
    h = hd + 0; if (scored == 1) { lo = h; hi = h } else { if (h < lo) lo = h; if (h > hi) hi = h }
  }
  END {
    rms = scored ? root(se / scored) : -1
    printf "vm_pipeline_can: headings: %d (%d scored against the truth: RMS %.2f deg, worst %.2f, range %.1f..%.1f deg; %d stale, %d uncalibrated, %d initializing, %d nan, %d outside the truth)\n", n, scored, rms, worst, lo, hi, stale, uncal, init, nan, outside
    # The filter flags INITIALIZING until its heading sigma is under 5 deg (~5 s here at 25 Hz
    # magnetometer; longer when a loaded host stalls the guest): 2 s of usable headings suffice.
    if (scored < min_scored) { print "vm_pipeline_can: fewer than " min_scored " headings (2 s) past initialization"; exit 1 }
    if (uncal + nan > 0) exit 1
    if (!(rms < 3)) { print "vm_pipeline_can: heading RMS error against the truth >= 3 deg"; exit 1 }
    if (!(hi - lo > 20)) { print "vm_pipeline_can: the heading does not follow the turntable"; exit 1 }
  }' truth.csv heading.csv || fail "headings (see the line above)"
heading_rows=$(($(wc -l <heading.csv) - 1))
[ "$heading_rows" -ge "$HEADING_N" ] || fail "echo printed $heading_rows headings, expected $HEADING_N"
grep -q "SocketCAN $IFACE" reader.txt || fail "reader did not report reading SocketCAN $IFACE"
note "phase A passed"

# ---- B. `ecompass demo --can vcan1` while the simulator feeds the bus -------------------------
"$E" demo --can "$IFACE" --plain --duration "$DEMO_S" >demo.txt 2>&1 & demo=$!
pids="$demo"
sleep 2
"$E" sim --can "$IFACE" --scenario turntable --duration $((DEMO_S + 2)) --seed 6 $RATES --quiet \
     >sim_demo.txt 2>&1 & sim=$!
pids="$pids $sim"
wait_for "$demo" $((DEMO_S + 30)) || fail "demo --duration $DEMO_S still running after $((DEMO_S + 30)) s"
demo_rc=$wait_rc
wait_for "$sim" 10 || fail "sim did not end"
[ "$wait_rc" -eq 0 ] || fail "sim --can $IFACE (feeding the demo) exited $wait_rc"
pids=
note "demo: $(grep 'demo finished' demo.txt)"
[ "$demo_rc" -eq 0 ] || fail "ecompass demo --can $IFACE exited $demo_rc"
got=$(sed -n 's/^demo finished: \([0-9][0-9]*\) headings received.*/\1/p' demo.txt)
[ -n "$got" ] && [ "$got" -ge 50 ] || fail "demo received ${got:-no} headings (expected >= 50)"
grep -q "reading SocketCAN $IFACE" demo.txt || fail "demo never showed its reader reading SocketCAN $IFACE"
note "phase B passed"

# ---- C. The CAN FD variant on the FD-capable vcan0: one 64-byte frame carries all three sensors
FD_IFACE=vcan0
FD_S=6                                  # s of FD frames at 25 Hz
FD_N=100                                # raw accelerometer samples echo must print
[ -d /sys/class/net/$FD_IFACE ] || fail "no $FD_IFACE in this guest"
candump -L "$FD_IFACE" >candump_fd.log 2>candump_fd_err.txt & pids="$!"
"$E" echo ecompass/raw/accel --csv --samples $FD_N --duration 40 >raw_accel_fd.csv 2>echo_fd.txt & echo_fd=$!
"$E" reader --can "$FD_IFACE" --fd --duration 40 >reader_fd.txt 2>&1 & reader_fd=$!
pids="$pids $echo_fd $reader_fd"
sleep 4
"$E" sim --can "$FD_IFACE" --fd --scenario turntable --duration $FD_S --seed 8 --accel-rate 25 \
     >sim_fd.txt 2>&1 || fail "ecompass sim --can $FD_IFACE --fd exited $?"
echo_done "$echo_fd" raw_accel_fd.csv $FD_N ecompass/raw/accel
interrupt "$reader_fd" 20 "ecompass reader --can $FD_IFACE --fd"
sleep 0.3
stop_all
check_bus sim_fd.txt "CAN FD" candump_fd.log " $FD_IFACE [0-9A-F]*##"   # candump -L: FD frames with ##
# The decoded accelerometer: |a| near g on a turntable (level, pitch/roll 0), seq without gaps.
awk -F, 'NR > 1 {
    n++; a2 = $4 * $4 + $5 * $5 + $6 * $6
    if (a2 < 9.0 * 9.0 || a2 > 10.6 * 10.6) bad++
    if (n > 1 && $3 != prev + 1) gaps++
    prev = $3
  } END { printf "%d %d %d\n", n, bad + 0, gaps + 0 }' raw_accel_fd.csv >fd_check.txt
read fd_rows fd_bad fd_gaps <fd_check.txt
note "FD raw accel: $fd_rows samples, $fd_bad with |a| outside 9.0..10.6 m/s^2, $fd_gaps seq gaps"
[ "$fd_rows" -ge "$FD_N" ] || fail "echo printed $fd_rows FD accelerometer samples, expected $FD_N"
[ "$fd_bad" -eq 0 ] || fail "$fd_bad FD accelerometer samples with |a| far from g"
[ "$fd_gaps" -eq 0 ] || fail "$fd_gaps seq gaps in the FD accelerometer samples"
grep -q "SocketCAN $FD_IFACE" reader_fd.txt || fail "reader did not report reading SocketCAN $FD_IFACE"
note "phase C passed"
keep
echo "vm_pipeline_can: PASS"
