#!/bin/bash
# bench_zero_loss.sh: the issue-5 figure "zero frames lost while receiving at 100 % load of a
# 1 Mbit/s bus (about 8,000 classic 8-byte frames/s) for 60 s", measured with the real socket
# inside the VM harness. Boots the VM once and runs the transport's socketcan_load_bench inside;
# the bench prints frames sent/received/lost and the rate; its exit status is non-zero on loss.
#
# Usage: bench_zero_loss.sh [--bench PATH] [--duration S] [--cangen] [bench options, e.g.
#        --rcvbuf BYTES --rate N --batch N --interface IF]
#   --bench PATH   the socketcan_load_bench program (default: build/bin/socketcan_load_bench)
#   --duration S   seconds of load (default 60)
#   --cangen       also run can-utils alone as an independent reference: cangen -> candump on
#                  vcan0, bursts of 8 frames with a 1 ms gap, duration x 8,000 frames. cangen
#                  paces by sleeping after each burst, and a guest sleep under TCG overshoots
#                  (a 0.125 ms gap per frame gave ~830 frames/s, 8 per 1 ms ~2,800 frames/s), so
#                  this reference is slower than 8,000 frames/s; unpaced (-g 0) cangen sent
#                  ~40,000 frames/s and candump (writing text) lost ~45 %.
# Exit: the bench's exit status (77 when the VM cannot run on this host).
set -u -o pipefail
here=$(cd "$(dirname "$0")" && pwd)
bench=$here/../../build/bin/socketcan_load_bench
duration=60
cangen=0
declare -a bench_args=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --bench) bench=${2:?}; shift 2 ;;
    --duration) duration=${2:?}; shift 2 ;;
    --cangen) cangen=1; shift ;;
    --) shift; bench_args+=("$@"); break ;;
    -h|--help) sed -n '2,/^set -u/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    --rate|--batch|--rcvbuf|--interface) bench_args+=("$1" "${2:?$1 needs a value}"); shift 2 ;;
    *) bench_args+=("$1"); shift ;;  # anything else goes to the bench as is
  esac
done
[[ $duration =~ ^[0-9]+$ && $duration -gt 0 ]] || { echo "bench_zero_loss: --duration must be a positive integer" >&2; exit 2; }
[[ -x $bench ]] || { echo "bench_zero_loss: $bench not built (cmake --build BUILD --target socketcan_load_bench)" >&2; exit 2; }
bench=$(readlink -f "$bench")
limit=$((duration + 180))

echo "== zero-loss receive at 100 % load of a 1 Mbit/s bus, ${duration} s, real SocketCAN (vcan) in qemu =="
"$here/run_in_vm.sh" --timeout "$limit" -- "$bench" --duration "$duration" "${bench_args[@]}"
rc=$?

if [[ $cangen == 1 && $rc -ne 77 ]]; then
  # Reference without project code: cangen in bursts of 8 with a 1 ms gap (-p 10: wait on
  # ENOBUFS instead of failing), 8-byte frames, incrementing payload; candump -d reports drops.
  n=$((duration * 8000))
  echo "== reference: cangen -> candump, $n 8-byte frames in bursts of 8 every 1 ms =="
  "$here/run_in_vm.sh" --timeout "$limit" -- /bin/sh -c "
    candump -d -r 4194304 vcan0 >/tmp/rx.txt 2>/tmp/rx.err & pid=\$!
    until grep -q '^ *vcan0' /proc/net/can/rcvlist_all; do sleep 0.05; done
    read t0 _ </proc/uptime
    cangen vcan0 -g 1 -c 8 -I 123 -L 8 -D i -n $n -p 10 || echo 'cangen failed'
    read t1 _ </proc/uptime
    sleep 1; kill -INT \$pid; wait \$pid
    got=\$(grep -c vcan0 /tmp/rx.txt)
    drops=\$(grep -ci dropped /tmp/rx.txt /tmp/rx.err | awk -F: '{ s += \$NF } END { print s + 0 }')
    awk -v n=$n -v got=\$got -v t0=\$t0 -v t1=\$t1 -v d=\$drops 'BEGIN {
      printf \"cangen sent %d frames in %.1f s (%.0f frames/s); candump received %d, lost %d, drop reports %d\n\",
             n, t1 - t0, n / (t1 - t0), got, n - got, d }'
    [ \$got -eq $n ]"
fi
exit $rc
