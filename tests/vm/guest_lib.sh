# guest_lib.sh: shell helpers shared by the VM test scripts (pipeline_can.sh, flood_can.sh), which
# source it from their own directory (run with run_in_vm.sh --share of tests/vm). Set TEST_NAME
# (the prefix of every line printed) before sourcing; `pids` holds the background programs to stop.
t_begin=$(date +%s)
pids=
note() { echo "$TEST_NAME: [$(( $(date +%s) - t_begin )) s] $*"; }
# stop_all: SIGINT to every program in $pids, SIGKILL a second later to those still running.
stop_all() {
  for p in $pids; do kill -INT "$p" 2>/dev/null; done
  sleep 1
  for p in $pids; do kill -KILL "$p" 2>/dev/null; done
  pids=
}
show() { for f in "$@"; do [ -f "$f" ] && { echo "----- $f (last 25 lines)"; tail -n 25 "$f"; }; done; }
# wait_for PID SECONDS: 0 when PID exited (its status in $wait_rc), 1 when still running after.
wait_for() {
  i=0
  while kill -0 "$1" 2>/dev/null; do
    [ "$i" -ge $(( $2 * 10 )) ] && return 1
    sleep 0.1; i=$((i + 1))
  done
  wait "$1"; wait_rc=$?
  return 0
}
# check_raw_mag CANDUMP_LOG RAW_MAG_CSV MAG_ID ALL: the raw magnetometer samples `echo --csv`
# printed carry, each to the microsecond, the kernel receive stamp candump got for a frame of id
# MAG_ID (the sender's clock is not on the bus), in order, seq without gaps, |field| 15..150 uT;
# ALL=1: and every such frame on the bus became a sample. Prints a summary line; 1 on failure.
# (busybox awk has no sqrt(): Newton's iteration below.)
check_raw_mag() {
  awk -F, -v id="$3" -v all="$4" -v name="$TEST_NAME" '
  function root(v,  r, i) { if (v <= 0) return 0; r = v > 1 ? v : 1; for (i = 0; i < 60; i++) r = (r + v / r) / 2; return r }
  FNR == NR {  # candump -L: (SEC.USEC) IFACE ID#DATA
    split($0, f, " "); split(f[3], idd, "#")
    if (idd[1] == id) { t = substr(f[1], 2, length(f[1]) - 2); kernel[t] = 1; nk++ }
    next }
  FNR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
  {
    n++
    s = $(col["stamp_s"]); us = substr(s, 1, index(s, ".") + 6)  # ns -> us, truncated like the kernel
    if (us in kernel) matched++; else if (bad == "") bad = s
    seq = $(col["seq"]) + 0
    if (n > 1 && seq != last_seq + 1) gaps++
    if (n > 1 && s <= last_s) disorder++
    last_seq = seq; last_s = s
    x = $(col["field_uT_x"]); y = $(col["field_uT_y"]); z = $(col["field_uT_z"])
    m = root(x * x + y * y + z * z)
    if (!(m > 15 && m < 150)) { odd++; odd_m = m }
  }
  END {
    printf name ": raw mag: %d samples, %d with the kernel stamp candump saw for id %s (of %d such frames), %d seq gaps, %d out of order, %d implausible magnitudes\n", n, matched, id, nk, gaps, disorder, odd
    if (n < 1) { print name ": no raw magnetometer sample"; exit 1 }
    if (matched != n) { print name ": stamp " bad " is no kernel receive time of a magnetometer frame"; exit 1 }
    if (gaps + disorder > 0) exit 1
    if (all && n != nk) { print name ": " nk - n " magnetometer frames on the bus became no sample"; exit 1 }
    if (odd > 0) { print name ": |field| " odd_m " uT"; exit 1 }
  }' "$1" "$2"
}
