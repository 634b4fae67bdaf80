#!/bin/sh
# Checks deploy/systemd/*.service with systemd's own parser (systemd-analyze verify): unknown
# keys, bad values and missing executables are errors. The units name /usr/local/bin/ecompass
# (where deploy/README.md installs it) and /usr/bin/fastdds; the copies checked here point at the
# build's ecompass instead, so the check does not need an installed one. Running them needs a
# machine booted with systemd, which this test does not assume.
set -eu
[ $# -eq 2 ] || { echo "usage: $0 UNIT_DIR ECOMPASS_BINARY" >&2; exit 2; }
units=$1 ecompass=$2
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "SKIP: systemd-analyze is not installed (Debian package systemd)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rc=0
for unit in "$units"/*.service; do
  name=$(basename "$unit")
  sed "s#/usr/local/bin/ecompass#$ecompass#g" "$unit" > "$tmp/$name"
  out=$(systemd-analyze verify --man=no "$tmp/$name" 2>&1 || true)
  # fastdds may be absent where only the components are installed; everything else is an error.
  out=$(printf '%s\n' "$out" | grep -v '^$' | grep -v 'Command /usr/bin/fastdds is not executable' || true)
  if [ -n "$out" ]; then
    echo "FAIL $name:"; printf '%s\n' "$out"; rc=1
  else
    echo "ok   $name"
  fi
done
exit $rc
