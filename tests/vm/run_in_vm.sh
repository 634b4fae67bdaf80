#!/bin/bash
# run_in_vm.sh: run one command inside a throw-away qemu VM that boots Debian's own kernel with
# real SocketCAN (vcan), and return the command's exit status to the host.
#
# This machine's kernel (and many CI kernels) has no CAN at all, so the project's SocketCAN code is
# tested against the real kernel stack inside qemu (TCG, no KVM needed). Facts behind the choices
# below (module order, qemu flags, pitfalls): ../../../shared/PLATFORM.md, section "SocketCAN".
#
# Usage: run_in_vm.sh [options] -- COMMAND [ARGS...]
#   COMMAND is run in the guest by /bin/sh (dash) as root, from the host's current directory path
#   (created in the guest). Every argument that names an existing host file by absolute path is
#   copied into the guest at the same path (executables with their ldd closure).
#
# Options:
#   --timeout S        wall-clock limit for the whole VM run, boot included (default 300)
#   --bin PATH         also copy this host file (and, if it is an ELF program, its libraries) into
#                      the guest at the same path; repeatable
#   --share DIR        mount host DIR read-only at the same path in the guest (9p); repeatable
#   --out DIR          mount host DIR read-write at the same path in the guest (9p); repeatable
#   --vcan NAME:MTU    create a vcan interface (MTU 16 = classic CAN only, 72 = CAN FD); repeatable;
#                      default: vcan0:72 (CAN FD capable) and vcan1:16 (classic only)
#   --env NAME=VALUE   set an environment variable for COMMAND; repeatable (GTEST_* variables of
#                      the host are passed through automatically)
#   --mem MB           guest memory (default 512)
#   --smp N            guest CPUs (default 2)
#   --quiet            do not print the harness's own progress lines (stderr)
#   --prepare          only fetch the kernel into the cache and exit 0 (77 if impossible)
#
# Exit status: COMMAND's exit status; 77 when the VM cannot run at all on this host (no qemu, no
# kernel package obtainable; the reason is printed), for ctest's SKIP_RETURN_CODE; 124 on timeout;
# 125 when the guest never reported a result (boot failure; the console is printed); 2 on bad
# usage or a missing helper package.
#
# Environment:
#   ECOMPASS_VM_CACHE       cache directory (default ${XDG_CACHE_HOME:-$HOME/.cache}/ecompass-vm):
#                           the kernel .deb and the few files extracted from it
#   ECOMPASS_VM_KERNEL_PKG  kernel package to use (default: what linux-image-amd64 depends on,
#                           with -unsigned appended)
#   ECOMPASS_VM_KERNEL_DEB  path of an already downloaded kernel .deb (no apt access needed)
#   ECOMPASS_VM_QEMU        qemu binary (default qemu-system-x86_64)
#   ECOMPASS_VM_QEMU_ARGS   extra qemu flags (split on spaces)
#   ECOMPASS_VM_PVH=0       boot the compressed bzImage instead of the unpacked ELF kernel (PVH)
#   ECOMPASS_VM_KEEP=1      keep the per-run work directory (initramfs, console log)
#   ECOMPASS_VM_STRIP=0     copy ELF files with their debug sections (default: objcopy
#                           --strip-debug, which keeps the guest's RAM-backed root file system free)
set -u -o pipefail

readonly SKIP=77
readonly SELF=run_in_vm

timeout_s=300
mem_mb=512
smp=2
quiet=0
prepare_only=0
declare -a extra_bins=() shares_ro=() shares_rw=() vcans=() envs=()

say() { [[ $quiet == 1 ]] || printf '%s: %s\n' "$SELF" "$*" >&2; }
die() { printf '%s: error: %s\n' "$SELF" "$1" >&2; exit "${2:-2}"; }
skip() { printf '%s: SKIPPED: %s\n' "$SELF" "$*" >&2; exit "$SKIP"; }
now() { printf '%s' "${EPOCHREALTIME/,/.}"; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

while [[ $# -gt 0 ]]; do
  case $1 in
    --timeout) timeout_s=${2:?--timeout needs seconds}; shift 2 ;;
    --bin) extra_bins+=("${2:?--bin needs a path}"); shift 2 ;;
    --share) shares_ro+=("${2:?--share needs a directory}"); shift 2 ;;
    --out) shares_rw+=("${2:?--out needs a directory}"); shift 2 ;;
    --vcan) vcans+=("${2:?--vcan needs NAME:MTU}"); shift 2 ;;
    --env) envs+=("${2:?--env needs NAME=VALUE}"); shift 2 ;;
    --mem) mem_mb=${2:?--mem needs MB}; shift 2 ;;
    --smp) smp=${2:?--smp needs a count}; shift 2 ;;
    --quiet) quiet=1; shift ;;
    --prepare) prepare_only=1; shift ;;
    --) shift; break ;;
    -h|--help) sed -n '2,/^set -u/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown option '$1' (the command goes after --; see --help)" ;;
  esac
done
[[ $prepare_only == 1 || $# -gt 0 ]] || die "no command given (usage: $0 [options] -- COMMAND [ARGS...])"
[[ $timeout_s =~ ^[0-9]+$ && $timeout_s -gt 0 ]] || die "--timeout must be a positive integer, got '$timeout_s'"
[[ $mem_mb =~ ^[0-9]+$ ]] || die "--mem must be an integer (MB), got '$mem_mb'"
[[ $smp =~ ^[0-9]+$ ]] || die "--smp must be an integer, got '$smp'"
[[ ${#vcans[@]} -gt 0 ]] || vcans=(vcan0:72 vcan1:16)
for v in "${vcans[@]}"; do
  [[ $v =~ ^[a-zA-Z0-9_]{1,15}:(16|72)$ ]] || die "--vcan '$v' is not NAME:16 or NAME:72"
done
for e in "${envs[@]}"; do
  [[ $e =~ ^[A-Za-z_][A-Za-z0-9_]*= ]] || die "--env '$e' is not NAME=VALUE"
done
while IFS='=' read -r name _; do envs+=("$name=${!name}"); done < <(env | grep -E '^GTEST_[A-Z_]*=' || true)

# ---- What the host must have -------------------------------------------------------------------
qemu=${ECOMPASS_VM_QEMU:-qemu-system-x86_64}
command -v "$qemu" >/dev/null 2>&1 ||
  skip "no '$qemu' on this host, so no VM with a CAN-capable kernel can run (Debian package qemu-system-x86)"

need_tool() { # tool package
  command -v "$1" >/dev/null 2>&1 || die "'$1' not found: install the Debian package $2"
}
need_tool dpkg-deb dpkg
need_tool cpio cpio
need_tool ldd libc-bin
need_tool flock util-linux
strip_debug=0
[[ ${ECOMPASS_VM_STRIP:-1} != 0 ]] && command -v objcopy >/dev/null 2>&1 && strip_debug=1
busybox_bin=$(command -v busybox 2>/dev/null || true)
# ldd_of PATH: ldd's report (never fails; with pipefail, `ldd | grep` would take ldd's status).
ldd_of() { LC_ALL=C ldd "$1" 2>&1 || true; }
is_static() { local out; out=$(ldd_of "$1"); [[ $out == *'not a dynamic'* || $out == *'statically linked'* ]]; }
[[ -n $busybox_bin ]] && is_static "$busybox_bin" ||
  die "a statically linked busybox is needed for the guest: install the Debian package busybox-static"
dash_bin=$(command -v dash 2>/dev/null) || die "'dash' not found: install the Debian package dash"
ip_bin=$(command -v ip 2>/dev/null || ls /usr/sbin/ip /sbin/ip 2>/dev/null | head -n1)
[[ -n $ip_bin ]] || die "iproute2's 'ip' not found: install the Debian package iproute2"
# can-utils: an independent frame source and sink inside the guest (issue 5).
declare -a can_utils=()
for t in cansend candump canplayer cangen cansequence canbusload cansniffer canfdtest cangw \
         isotpsend isotprecv isotpdump log2asc asc2log log2long; do
  p=$(command -v "$t" 2>/dev/null) && can_utils+=("$p")
done
[[ ${#can_utils[@]} -gt 0 ]] || die "can-utils not found (cansend, candump, ...): install the Debian package can-utils"

# ---- Kernel: Debian's own package, cached ------------------------------------------------------
cache=${ECOMPASS_VM_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/ecompass-vm}
mkdir -p "$cache" || die "cannot create the cache directory $cache"
exec 9>"$cache/.lock"

t_start=$(now)
kernel_pkg=${ECOMPASS_VM_KERNEL_PKG:-}
if [[ -z $kernel_pkg && -n ${ECOMPASS_VM_KERNEL_DEB:-} ]]; then
  kernel_pkg=$(dpkg-deb -f "$ECOMPASS_VM_KERNEL_DEB" Package 2>/dev/null) ||
    die "ECOMPASS_VM_KERNEL_DEB=$ECOMPASS_VM_KERNEL_DEB is not a readable .deb"
fi
if [[ -z $kernel_pkg ]]; then
  # The metapackage names the current ABI, e.g. linux-image-6.1.0-58-amd64; the -unsigned variant
  # holds the same kernel and modules without the Secure Boot signatures (PLATFORM.md). The answer
  # is remembered for 12 hours (apt-cache takes seconds on a busy host).
  answer=$cache/kernel-package
  if [[ -s $answer && -n $(find "$answer" -mmin -720 2>/dev/null) ]]; then
    kernel_pkg=$(<"$answer")
  else
    dep=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '$1 == "Depends:" && $2 ~ /^linux-image-[0-9]/ { print $2; exit }')
    if [[ -n $dep ]]; then
      kernel_pkg=${dep%-unsigned}-unsigned
      printf '%s\n' "$kernel_pkg" >"$answer.$$" && mv "$answer.$$" "$answer"
    fi
  fi
fi
if [[ -z $kernel_pkg ]]; then
  # No apt metadata (offline, or not Debian): fall back to a kernel cached earlier.
  kernel_pkg=$(ls -1d "$cache"/kernel-linux-image-*/ 2>/dev/null | sort -V | tail -n1 | sed 's|.*/kernel-||; s|/$||')
  [[ -n $kernel_pkg ]] ||
    skip "cannot tell which kernel package to use: 'apt-cache depends linux-image-amd64' names none and $cache holds no kernel (set ECOMPASS_VM_KERNEL_DEB to a linux-image-*-amd64-unsigned .deb)"
fi
kdir=$cache/kernel-$kernel_pkg

fetch_kernel() {
  local deb=${ECOMPASS_VM_KERNEL_DEB:-} tmp
  if [[ -z $deb ]]; then
    deb=$(ls -1 "$cache/debs/${kernel_pkg}"_*.deb /var/cache/apt/archives/"${kernel_pkg}"_*.deb 2>/dev/null | sort -V | tail -n1)
  fi
  if [[ -z $deb ]]; then
    command -v apt-get >/dev/null 2>&1 || skip "no apt-get to download the kernel package $kernel_pkg"
    say "downloading $kernel_pkg (once; cached in $cache)"
    mkdir -p "$cache/debs"
    tmp=$(mktemp -d "$cache/debs/.dl.XXXXXX")
    if ! (cd "$tmp" && apt-get download -q "$kernel_pkg" >"$tmp/apt.log" 2>&1); then
      sed 's/^/  apt-get: /' "$tmp/apt.log" >&2
      rm -rf "$tmp"
      skip "the kernel package $kernel_pkg cannot be downloaded (apt-get download failed, see above)"
    fi
    deb=$(ls -1 "$tmp"/*.deb | head -n1)
    mv "$deb" "$cache/debs/" && deb=$cache/debs/$(basename "$deb")
    rm -rf "$tmp"
  fi
  say "unpacking the kernel and the CAN, 9p and virtio modules from $(basename "$deb")"
  tmp=$(mktemp -d "$cache/.unpack.XXXXXX")
  # Only what the guest needs: the full package unpacks to ~400 MB.
  if ! dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$tmp" --wildcards \
        './boot/vmlinuz-*' '*/kernel/drivers/net/can/*' '*/kernel/net/can/*' '*/kernel/net/9p/*' \
        '*/kernel/fs/9p/*' '*/kernel/fs/netfs/*' '*/kernel/fs/fscache/*' '*/kernel/drivers/virtio/*' \
        2>"$tmp/tar.log"; then
    sed 's/^/  tar: /' "$tmp/tar.log" >&2
    rm -rf "$tmp"
    die "cannot unpack $deb" 125
  fi
  local vmlinuz moddir
  vmlinuz=$(ls -1 "$tmp"/boot/vmlinuz-* 2>/dev/null | head -n1)
  moddir=$(ls -1d "$tmp"/lib/modules/*/ "$tmp"/usr/lib/modules/*/ 2>/dev/null | head -n1)
  if [[ -z $vmlinuz || -z $moddir ]]; then
    rm -rf "$tmp"; die "$deb holds no boot/vmlinuz-* or lib/modules/*: not a kernel image package" 125
  fi
  mkdir -p "$tmp/k"
  mv "$vmlinuz" "$tmp/k/vmlinuz"
  mv "$moddir" "$tmp/k/modules"
  basename "$moddir" >"$tmp/k/release"
  rm -rf "$kdir"
  mv "$tmp/k" "$kdir"
  rm -rf "$tmp"
}

# The bzImage decompresses itself in the guest, which under TCG takes 5-13 s. Debian's kernel has a
# PVH entry point (CONFIG_PVH), so qemu can boot the uncompressed ELF directly: unpack it once.
unpack_vmlinux() {
  local off
  off=$(LC_ALL=C grep -obUaP '\xfd\x37\x7a\x58\x5a\x00' "$kdir/vmlinuz" 2>/dev/null | head -n1 | cut -d: -f1)
  if [[ -n $off ]] && command -v xz >/dev/null && command -v readelf >/dev/null; then
    # xz stops with an error at the data after the stream; the result is checked instead.
    tail -c +$((off + 1)) "$kdir/vmlinuz" | xz -dc >"$kdir/vmlinux.tmp" 2>/dev/null
    # XEN_ELFNOTE_PHYS32_ENTRY (18) is the PVH entry note.
    if LC_ALL=C readelf -n "$kdir/vmlinux.tmp" 2>/dev/null | grep -q 'Unknown note type: (0x00000012)'; then
      mv "$kdir/vmlinux.tmp" "$kdir/vmlinux"; return
    fi
  fi
  rm -f "$kdir/vmlinux.tmp"; : >"$kdir/vmlinux.none"
}
flock 9
[[ -s $kdir/vmlinuz && -s $kdir/release ]] || fetch_kernel
[[ ${ECOMPASS_VM_PVH:-1} == 0 || -s $kdir/vmlinux || -e $kdir/vmlinux.none ]] || unpack_vmlinux
flock -u 9
boot_image=$kdir/vmlinuz
[[ ${ECOMPASS_VM_PVH:-1} != 0 && -s $kdir/vmlinux ]] && boot_image=$kdir/vmlinux
kernel_release=$(<"$kdir/release")
t_kernel=$(now)
[[ $prepare_only == 1 ]] && { say "kernel $kernel_release ready in $kdir"; exit 0; }

# Module load order by hand (the .deb has no modules.dep): PLATFORM.md.
can_modules=(drivers/net/can/dev/can-dev drivers/net/can/vcan net/can/can net/can/can-raw
             net/can/can-bcm net/can/can-gw net/can/can-isotp)
p9_modules=(drivers/virtio/virtio_ring drivers/virtio/virtio drivers/virtio/virtio_pci_modern_dev
            drivers/virtio/virtio_pci_legacy_dev drivers/virtio/virtio_pci net/9p/9pnet
            net/9p/9pnet_virtio fs/netfs/netfs fs/fscache/fscache fs/9p/9p)

# ---- Initramfs ---------------------------------------------------------------------------------
# Two cpio archives, concatenated (the kernel unpacks them in order): a base image cached per
# kernel and host toolset (busybox, dash, iproute2's ip, can-utils, the modules), and a small
# per-run one (init, the command, the files it names and their libraries).
work=$(mktemp -d "${TMPDIR:-/tmp}/ecompass-vm.XXXXXX") || die "cannot create a work directory"
qemu_pid=
cleanup() {
  [[ -n $qemu_pid ]] && kill "$qemu_pid" 2>/dev/null
  if [[ ${ECOMPASS_VM_KEEP:-0} == 1 ]]; then say "work directory kept: $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

base_root=
root=
# copy_to_guest HOSTPATH [GUESTPATH]: the file's content (symlinks followed) at GUESTPATH, whose
# directory part is canonicalised so that it lands behind the guest's merged-/usr symlinks.
copy_to_guest() {
  local src=$1 dst=${2:-$1} dir name
  dir=$(readlink -f "${dst%/*}/")
  name=${dst##*/}
  case $dir in /bin|/bin/*|/sbin|/sbin/*|/lib|/lib/*|/lib64|/lib64/*) dir=/usr$dir ;; esac
  [[ -e $root$dir/$name || ( -n $base_root && -e $base_root$dir/$name ) ]] && return 0
  mkdir -p "$root$dir" || die "cannot create $dir in the guest image" 125
  # ELF files go in without their debug sections: the guest's root file system is a RAM-backed
  # rootfs whose size limit is a fraction of the guest memory (~131 MiB at --mem 512), and a
  # RelWithDebInfo `ecompass` is ~160 MiB with DWARF, ~2.5 MiB without. Copied whole, it filled
  # the rootfs, so every write inside the guest (logs, truth CSVs, /tmp) failed with ENOSPC,
  # including the redirected stderr carrying the program's own error message.
  if [[ $strip_debug == 1 ]] && is_elf "$src" && objcopy --strip-debug "$src" "$root$dir/$name" 2>/dev/null; then
    chmod --reference="$(readlink -f "$src")" "$root$dir/$name" 2>/dev/null
    return 0
  fi
  cp -L "$src" "$root$dir/$name" || die "cannot copy $src into the guest image" 125
}
# copy_program PATH: the program and its ldd closure (runtime-dlopen'ed libraries are not found).
copy_program() {
  local prog=$1 lib report
  copy_to_guest "$prog"
  is_static "$prog" && return 0
  report=$(ldd_of "$prog")
  if [[ $report == *'not found'* ]]; then
    die "$prog needs libraries this host cannot find: $(grep 'not found' <<<"$report" | tr -s ' \t\n' ' ')" 125
  fi
  while read -r lib; do
    [[ -n $lib ]] && copy_to_guest "$lib"
  done < <(awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }' <<<"$report")
}
is_elf() { [[ $(head -c 4 "$1" 2>/dev/null | od -An -c | tr -d ' ') == '177ELF' ]]; }
make_cpio() { # DIR OUTPUT
  (cd "$1" && find . -mindepth 1 | LC_ALL=C sort | cpio -o -H newc --quiet >"$2") || die "cannot build the initramfs" 125
}

build_base() { # DIR
  local out=$1
  root=$out/root
  mkdir -p "$root"/{usr/bin,usr/sbin,usr/lib,usr/lib64,etc,proc,sys,dev,tmp,run,root,mnt}
  ln -s usr/bin "$root/bin"; ln -s usr/sbin "$root/sbin"; ln -s usr/lib "$root/lib"; ln -s usr/lib64 "$root/lib64"
  chmod 1777 "$root/tmp"
  copy_to_guest "$busybox_bin" /usr/bin/busybox
  copy_program "$dash_bin"; ln -sf dash "$root/usr/bin/sh"
  copy_program "$ip_bin"
  for p in "${can_utils[@]}"; do copy_program "$p"; done
  # busybox applets for what is not a real program in the image (never `ip` or `sh`: busybox's
  # shell prefers its own applets, which is why /bin/sh is dash).
  for a in $("$busybox_bin" --list); do
    case $a in sh|ash|hush|ip|linuxrc) continue ;; esac
    [[ -e $root/usr/bin/$a || -e $root/usr/sbin/$a ]] || ln -s busybox "$root/usr/bin/$a"
  done
  mkdir -p "$root/lib/modules/$kernel_release"
  local list m
  local -a mods
  for list in can 9p; do
    if [[ $list == can ]]; then mods=("${can_modules[@]}"); else mods=("${p9_modules[@]}"); fi
    for m in "${mods[@]}"; do
      if [[ -f $kdir/modules/kernel/$m.ko ]]; then
        cp "$kdir/modules/kernel/$m.ko" "$root/lib/modules/$kernel_release/"
        echo "${m##*/}.ko" >>"$root/etc/vm-modules-$list"
      fi
    done
  done
  [[ -s $root/etc/vm-modules-can ]] || die "the kernel package holds none of the CAN modules (${can_modules[*]})" 125
  printf 'root:x:0:0:root:/root:/bin/sh\n' >"$root/etc/passwd"
  printf 'root:x:0:\n' >"$root/etc/group"
  make_cpio "$root" "$out/base.cpio"
}

# Cache key: this script, the kernel, and the host's installed packages (dpkg's status file).
base_key=$( { cat "$0"; stat -c '%n %s %Y' "$kdir/vmlinuz" /var/lib/dpkg/status "$busybox_bin" "$dash_bin" \
               "$ip_bin" "${can_utils[@]}" 2>/dev/null; } | md5sum | cut -c1-16)
base=$cache/base-$base_key
flock 9
if [[ ! -s $base/base.cpio ]]; then
  rm -rf "$cache"/base-*  # older toolsets
  tmp=$(mktemp -d "$cache/.base.XXXXXX")
  ( build_base "$tmp" ) || { rm -rf "$tmp"; exit 125; }
  mv "$tmp" "$base"
fi
flock -u 9
base_root=$base/root
root=$work/root
mkdir -p "$root/run" "$root/etc"

# The command and the files it names.
for f in "${extra_bins[@]}"; do
  [[ -f $f ]] || die "--bin $f: no such file"
  f=$(readlink -f "$f")
  if is_elf "$f"; then copy_program "$f"; else copy_to_guest "$f"; fi
done
cmd0=$1
if [[ $cmd0 != */* ]]; then
  resolved=$(command -v "$cmd0" 2>/dev/null || true)
  [[ -e $base_root/usr/bin/$cmd0 || -e $base_root/usr/sbin/$cmd0 || $resolved != /* ]] || cmd0=$resolved
fi
[[ $cmd0 == */* && ! -e $cmd0 ]] && die "command '$cmd0' does not exist on the host"
for a in "$cmd0" "${@:2}"; do
  if [[ $a == /* && -f $a ]]; then
    if is_elf "$a"; then copy_program "$a"; else copy_to_guest "$a"; fi
  fi
done
for d in "${shares_ro[@]}" "${shares_rw[@]}"; do
  [[ -d $d && $d == /* ]] || die "--share/--out '$d' must be an existing absolute directory"
done

# POSIX single quoting for dash: ' becomes '\''.
q() { local s=${1//\'/\'\\\'\'}; printf "'%s'" "$s"; }
nonce=$(od -An -N6 -tx1 /dev/urandom | tr -d ' \n')
begin_marker="@@ECOMPASS-VM-BEGIN-$nonce@@"
exit_marker="@@ECOMPASS-VM-EXIT-$nonce="
{
  echo 'export PATH=/usr/sbin:/usr/bin HOME=/root TMPDIR=/tmp LANG=C.UTF-8'
  for e in "${envs[@]}"; do printf 'export %s=%s\n' "${e%%=*}" "$(q "${e#*=}")"; done
  printf 'mkdir -p %s 2>/dev/null; cd %s 2>/dev/null || cd /\n' "$(q "$PWD")" "$(q "$PWD")"
  printf 'exec'; printf ' %s' "$(q "$cmd0")"; for a in "${@:2}"; do printf ' %s' "$(q "$a")"; done; echo
} >"$root/run/command.sh"

{
  echo '#!/bin/sh'
  echo '# Guest init, written by run_in_vm.sh.'
  echo 'export PATH=/usr/sbin:/usr/bin'
  echo 'hostname ecompass-vm'
  echo 'mount -t proc proc /proc; mount -t sysfs sysfs /sys; mount -t devtmpfs devtmpfs /dev'
  echo 'mkdir -p /dev/shm /dev/pts; mount -t tmpfs -o mode=1777 shm /dev/shm; mount -t devpts devpts /dev/pts'
  echo 'stop() { sync; poweroff -f; reboot -f; }'
  echo "fail() { echo; echo \"run_in_vm guest: \$*\"; echo '${exit_marker}125@@'; stop; }"
  guest_mods='$(cat /etc/vm-modules-can)'
  [[ ${#shares_ro[@]} -gt 0 || ${#shares_rw[@]} -gt 0 ]] && guest_mods+=' $(cat /etc/vm-modules-9p)'
  echo "for m in $guest_mods; do insmod /lib/modules/$kernel_release/\$m || fail \"insmod \$m failed\"; done"
  echo 'ip link set lo up && ip link set lo multicast on || fail "cannot bring lo up"'
  for v in "${vcans[@]}"; do
    echo "ip link add dev ${v%%:*} type vcan && ip link set ${v%%:*} mtu ${v##*:} && ip link set ${v%%:*} up || fail 'cannot create ${v%%:*}'"
  done
  i=0
  for d in "${shares_ro[@]}"; do
    echo "mkdir -p $(q "$d") && mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144,ro share$i $(q "$d") || fail 'cannot mount the 9p share $d'"
    i=$((i + 1))
  done
  for d in "${shares_rw[@]}"; do
    echo "mkdir -p $(q "$d") && mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 share$i $(q "$d") || fail 'cannot mount the 9p share $d'"
    i=$((i + 1))
  done
  echo 'read up _ </proc/uptime'
  echo "echo; echo \"run_in_vm guest: ready after \$up s of guest uptime\"; echo '$begin_marker'"
  # Shown with the command's output: a full rootfs makes writes fail (ENOSPC) without a clue.
  cat <<'EOF'
set -- $(stat -f -c '%a %S' / 2>/dev/null)
if [ -n "${2:-}" ] && [ $(( $1 * $2 / 1048576 )) -lt 32 ]; then
  echo "run_in_vm guest: warning: only $(( $1 * $2 / 1048576 )) MiB free on the guest's root file system (RAM-backed, a fraction of --mem): writes may fail with ENOSPC"
fi
EOF
  echo '/bin/sh /run/command.sh </dev/null; rc=$?'
  echo "echo; echo '${exit_marker}'\$rc'@@'"
  echo 'stop'
} >"$root/init"
chmod 755 "$root/init"

make_cpio "$root" "$work/run.cpio"
cat "$base/base.cpio" "$work/run.cpio" >"$work/initramfs.cpio" || die "cannot write $work/initramfs.cpio" 125
t_image=$(now)
say "kernel $kernel_release ($([[ $boot_image == */vmlinux ]] && echo "uncompressed, PVH entry" || echo bzImage)), initramfs $(( $(stat -c %s "$work/initramfs.cpio") / 1024 )) KiB; booting (limit ${timeout_s} s)"

# ---- Boot ---------------------------------------------------------------------------------------
declare -a qemu_args=(-nographic -no-reboot -m "$mem_mb" -smp "$smp" -cpu max -accel tcg,thread=multi
  -nic none -kernel "$boot_image" -initrd "$work/initramfs.cpio"
  -append 'console=ttyS0 quiet loglevel=3 panic=-1 oops=panic rdinit=/init')
# shellcheck disable=SC2206 # deliberately word-split: extra qemu flags for experiments
[[ -n ${ECOMPASS_VM_QEMU_ARGS:-} ]] && qemu_args+=($ECOMPASS_VM_QEMU_ARGS)
i=0
for d in "${shares_ro[@]}"; do
  qemu_args+=(-virtfs "local,path=$d,mount_tag=share$i,security_model=none,readonly=on"); i=$((i + 1))
done
for d in "${shares_rw[@]}"; do
  qemu_args+=(-virtfs "local,path=$d,mount_tag=share$i,security_model=none"); i=$((i + 1))
done

console=$work/console.log
mkfifo "$work/console.fifo" || die "cannot create a fifo in $work" 125
"$qemu" "${qemu_args[@]}" </dev/null >"$work/console.fifo" 2>&1 &
qemu_pid=$!
exec 3<"$work/console.fifo"

# Follow the console: print the command's output (between the markers) as it comes; keep the whole
# console in console.log for diagnosis. A read that times out keeps its partial line in `pending`.
rc=
state=boot
t_ready=
pending=
blanks=0
guest_up='?'
deadline=$(( EPOCHSECONDS + timeout_s ))
while :; do
  line=
  IFS= read -r -t 1 line <&3
  st=$?
  if (( st > 128 )); then          # timeout: partial input so far
    pending+=$line
    if (( EPOCHSECONDS >= deadline )); then state=timeout; break; fi
    continue
  fi
  line=$pending$line
  pending=
  if (( st != 0 )) && [[ -z $line ]]; then break; fi  # EOF: qemu is gone
  line=${line%$'\r'}
  printf '%s\n' "$line" >>"$console"
  case $line in
    *"$begin_marker"*) state=run; t_ready=$(now) ;;
    *'run_in_vm guest: ready after '*) guest_up=${line##*ready after }; guest_up=${guest_up%% *} ;;
    *"$exit_marker"*)
      rc=${line#*"$exit_marker"}; rc=${rc%%@@*}; state=finished
      # The guest echoes one newline before the marker (for output without a final newline).
      for (( ; blanks > 1; blanks-- )); do echo; done
      break ;;
    '') [[ $state == run ]] && blanks=$((blanks + 1)) ;;
    *)
      if [[ $state == run ]]; then
        for (( ; blanks > 0; blanks-- )); do echo; done
        printf '%s\n' "$line"
      fi ;;
  esac
  (( st != 0 )) && break
  if (( EPOCHSECONDS >= deadline )); then state=timeout; break; fi
done
# Let the guest power off by itself (it syncs first; up to 5 s), keeping its last words, then make
# sure qemu is gone.
if [[ $state == finished ]]; then
  while IFS= read -r -t 5 line <&3; do printf '%s\n' "${line%$'\r'}" >>"$console"; done
fi
exec 3<&-
kill "$qemu_pid" 2>/dev/null
wait "$qemu_pid" 2>/dev/null
qemu_rc=$?
qemu_pid=
t_end=$(now)

print_console() {
  echo "$SELF: --- guest console (last 40 lines) ---" >&2
  tr -d '\r' <"$console" | tail -n 40 | sed 's/^/  | /' >&2
  echo "$SELF: ---" >&2
}
case $state in
  finished)
    [[ $rc =~ ^[0-9]+$ ]] || { print_console; die "garbled result marker from the guest: '$rc'" 125; }
    boot_s=$(elapsed "$t_image" "${t_ready:-$t_end}")
    say "exit status $rc; boot $boot_s s (guest kernel uptime $guest_up s), command $(elapsed "${t_ready:-$t_end}" "$t_end") s, total $(elapsed "$t_start" "$t_end") s (kernel fetch $(elapsed "$t_start" "$t_kernel") s)"
    exit "$rc" ;;
  timeout)
    print_console
    if [[ -n $t_ready ]]; then die "the command did not finish within ${timeout_s} s (VM killed)" 124
    else die "the VM did not boot within ${timeout_s} s (VM killed)" 124; fi ;;
  *)
    print_console
    die "qemu exited (status $qemu_rc) without a result from the guest" 125 ;;
esac
