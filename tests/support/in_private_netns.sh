#!/bin/sh
# Runs a DDS test command confined by the project's network rule: no DDS packet may reach eth0.
#
# 1. Preferred: a fresh network namespace holding only loopback (with multicast switched on so
#    that Fast DDS and Cyclone DDS discover each other as on a real LAN). Needs root (ip netns).
# 2. Else an unprivileged user+network namespace (unshare -rn), same effect.
# 3. Else (no namespaces at all): the participants' own confinement to 127.0.0.1
#    (ECOMPASS_LOOPBACK=1, a transport whitelist) is the only guard; this is printed.
# Each test also gets its own DDS domain id (from its name) so that tests running in parallel
# never see each other's shared-memory segments.
set -eu
[ $# -ge 1 ] || { echo "usage: $0 COMMAND [ARGS...]" >&2; exit 2; }

export ECOMPASS_LOOPBACK=1
if [ -z "${ECOMPASS_DOMAIN:-}" ]; then
  sum=$(printf '%s' "$*" | cksum | cut -d' ' -f1)
  export ECOMPASS_DOMAIN=$((10 + sum % 200))
fi

if [ -n "${ECOMPASS_NETNS:-}" ]; then
  exec "$@"  # already inside a namespace made by this script
fi

IP=$(command -v ip || echo /sbin/ip)
if [ "$(id -u)" = 0 ] && "$IP" netns list >/dev/null 2>&1; then
  ns="ecompass-test-$$-$(od -An -N4 -tu4 /dev/urandom | tr -d ' ')"
  if "$IP" netns add "$ns" 2>/dev/null; then
    trap '"$IP" netns delete "$ns" 2>/dev/null || true' EXIT INT TERM
    "$IP" -n "$ns" link set lo up
    "$IP" -n "$ns" link set lo multicast on
    set +e
    ECOMPASS_NETNS="$ns" "$IP" netns exec "$ns" "$@"
    rc=$?
    exit $rc
  fi
fi

if command -v unshare >/dev/null 2>&1 && unshare -rn true 2>/dev/null; then
  ECOMPASS_NETNS=user exec unshare -rn sh -c \
    "$IP link set lo up && $IP link set lo multicast on && exec \"\$@\"" sh "$@"
fi

echo "in_private_netns: no network namespace available here; relying on the 127.0.0.1 transport whitelist (ECOMPASS_LOOPBACK=1)" >&2
exec "$@"
