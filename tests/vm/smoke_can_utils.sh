#!/bin/sh
# Smoke test run INSIDE the VM (run_in_vm.sh): proves the guest has real SocketCAN, with can-utils
# only (no project code), so a failure here points at the harness, not at transport/.
#   - vcan0 is CAN FD capable (MTU 72), vcan1 classic only (MTU 16);
#   - cansend -> candump over CAN_RAW: 11-bit, 29-bit, remote and a 64-byte CAN FD frame with BRS;
#   - a kernel-side filter (candump vcan0,123:7FF) passes only its id;
#   - an FD frame on the classic-only vcan1 is refused by the kernel;
#   - canplayer replays a candump log onto vcan0 and candump receives it.
# Waits are bounded (candump -T) and no pass/fail depends on timing.
set -u
failures=0
check() { # description, then a command that must succeed
  what=$1; shift
  if "$@"; then echo "PASS: $what"; else echo "FAIL: $what"; failures=$((failures + 1)); fi
}
# wait_receivers LIST N: until N receivers on vcan0 are registered in /proc/net/can/LIST
# (candump has bound its socket), at most ~5 s.
wait_receivers() {
  i=0
  while [ "$(grep -c '^ *vcan0' "/proc/net/can/$1" 2>/dev/null)" -lt "$2" ]; do
    i=$((i + 1)); [ $i -gt 100 ] && return 1
    sleep 0.05
  done
}
# frames FILE: the candump -L lines without their timestamps, and with the CANFD_FDF flag (0x04)
# cleared: Linux >= 6.0 sets it on every received FD frame (candump then prints ##5 for BRS where
# cansend was given ##1); canplayer and cansend do not need it.
frames() { sed 's/^([0-9.]*) //; s/##4/##0/; s/##5/##1/; s/##6/##2/; s/##7/##3/' "$1"; }

echo "kernel: $(uname -r)"
ip -details link show vcan0 | sed -n '1p'
ip -details link show vcan1 | sed -n '1p'
check "vcan0 has the CAN FD MTU 72" [ "$(cat /sys/class/net/vcan0/mtu)" = 72 ]
check "vcan1 has the classic CAN MTU 16" [ "$(cat /sys/class/net/vcan1/mtu)" = 16 ]

dir=$(mktemp -d)
fd_payload=000102030405060708090A0B0C0D0E0F101112131415161718191A1B1C1D1E1F202122232425262728292A2B2C2D2E2F303132333435363738393A3B3C3D3E3F
candump -L -n 4 -T 5000 vcan0 >"$dir/all.log" 2>"$dir/all.err" &
all_pid=$!
candump -L -n 1 -T 5000 vcan0,123:7FF >"$dir/filtered.log" 2>"$dir/filtered.err" &
filtered_pid=$!
check "the unfiltered candump socket is registered (rcvlist_all)" wait_receivers rcvlist_all 1
check "the filtered candump socket is registered (rcvlist_fil)" wait_receivers rcvlist_fil 1

check "cansend 11-bit frame" cansend vcan0 123#DEADBEEF
check "cansend 29-bit frame" cansend vcan0 12345678#0011223344556677
check "cansend remote frame" cansend vcan0 456#R
check "cansend 64-byte CAN FD frame with BRS" cansend vcan0 "1A0##1$fd_payload"
wait "$all_pid"; wait "$filtered_pid"
echo "candump vcan0 received:"; sed 's/^/  /' "$dir/all.log"
printf '123#DEADBEEF\n12345678#0011223344556677\n456#R\n1A0##1%s\n' "$fd_payload" | sed 's/^/vcan0 /' >"$dir/expected"
frames "$dir/all.log" >"$dir/got"
check "candump received exactly the 4 frames sent, in order" cmp -s "$dir/expected" "$dir/got"
check "kernel timestamps are present" grep -q '^([0-9]\{10\}\.[0-9]\{6\}) ' "$dir/all.log"
echo "candump vcan0,123:7FF received:"; sed 's/^/  /' "$dir/filtered.log"
check "the kernel filter 123:7FF passed only 0x123" [ "$(frames "$dir/filtered.log")" = "vcan0 123#DEADBEEF" ]

cansend vcan1 "1A0##1$fd_payload" >"$dir/fd_on_classic.err" 2>&1
rc=$?
echo "cansend FD on vcan1: exit $rc: $(cat "$dir/fd_on_classic.err")"
check "an FD frame on the classic-only vcan1 is refused" [ $rc -ne 0 ]

printf '(1436509052.249713) vcan0 111#01\n(1436509052.250713) vcan0 18FEC110##0112233\n(1436509052.251713) vcan0 222#0203\n' >"$dir/replay.log"
candump -L -n 3 -T 5000 vcan0 >"$dir/replayed.log" 2>&1 &
replay_pid=$!
check "candump for the replay registered" wait_receivers rcvlist_all 1
check "canplayer replays the log" canplayer -I "$dir/replay.log"
wait "$replay_pid"
echo "candump vcan0 received from canplayer:"; sed 's/^/  /' "$dir/replayed.log"
frames "$dir/replay.log" >"$dir/want2"; frames "$dir/replayed.log" >"$dir/got2"
check "canplayer's 3 frames arrived unchanged" cmp -s "$dir/want2" "$dir/got2"

rm -rf "$dir"
if [ $failures -eq 0 ]; then echo "smoke: all checks passed"; exit 0; fi
echo "smoke: $failures check(s) failed"
exit 1
