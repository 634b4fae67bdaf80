#!/usr/bin/env bash
# Builds Debian 12's own Fast DDS and Fast CDR source packages (the versions libfastrtps-dev and
# libfastcdr-dev install, with Debian's patches) under ThreadSanitizer, into PREFIX, for the TSan
# run of `./run sanitize thread`. Why: TSan sees only what is compiled with -fsanitize=thread;
# against Debian's uninstrumented libraries it cannot see Fast DDS's own atomics and lock-free
# queues, and reports the memory they order as races (see tests/support/tsan.supp). With both
# libraries instrumented, every synchronisation is visible and a report is a real finding.
#
#   tests/support/build_tsan_fastdds.sh PREFIX
#
# The sources come from deb.debian.org (Debian's archive, the same one apt-get uses), checked
# against the SHA-256 sums of the packages' .dsc files pinned below; PREFIX/.complete is written
# last, so an interrupted build is redone. Cold: 6.6 minutes on this 2-core machine (clang, -O1;
# measured); ccache makes a rebuild of the same sources mostly hits. Compiler output goes to logs
# kept in PREFIX.src when a step fails. Build dependencies are Debian packages
# (./run installs them: tao-pegtl-dev, libboost-dev, libasio-dev, libssl-dev, libtinyxml2-dev,
# libfoonathan-memory-dev, libsqlite3-dev, nlohmann-json3-dev).
set -euo pipefail
prefix=${1:?usage: build_tsan_fastdds.sh PREFIX}
[ -f "$prefix/.complete" ] && exit 0
rm -rf "$prefix"

archive=http://deb.debian.org/debian/pool/main/f
# package, file, SHA-256 (Checksums-Sha256 of fastdds_2.9.1+ds-1+deb12u2.dsc, fastcdr_1.0.26-1.dsc)
sources=(
  "fastcdr fastcdr_1.0.26.orig.tar.gz f1131d5a153f93d58b2e8eb77d86cfb99a544b65df3b961f41055aa7f61ed1ed"
  "fastcdr fastcdr_1.0.26-1.debian.tar.xz 972131203b74233073efa7901ec66807b7c37173d71d31fd235dab6acbd9e2d6"
  "fastdds fastdds_2.9.1+ds.orig.tar.xz ff2d3827d573468456cb8ae79e9b9b657137b40f33624381b2d4c7a9f1ad2512"
  "fastdds fastdds_2.9.1+ds-1+deb12u2.debian.tar.xz c4b5dbf9cb5ad43d5d9883ca86767d378d0c4ece920c4fdcbd63e2ab9a3fe270"
)
work="$prefix.src"
rm -rf "$work" && mkdir -p "$work/dl"
for entry in "${sources[@]}"; do
  read -r pkg file sum <<<"$entry"
  curl -fsS --retry 3 -o "$work/dl/$file" "$archive/$pkg/$file"
  echo "$sum  $work/dl/$file" | sha256sum -c --quiet - || {
    echo "build_tsan_fastdds: $file does not match its pinned SHA-256" >&2
    exit 1
  }
done

# Unpacks a package and applies Debian's patch series, as dpkg-source would; sets unpacked_dir.
# (Not run in $(...): errexit does not hold there, and a patch that fails must stop the build.)
unpack() {
  local pkg=$1 orig=$2 debian=$3 dir p series=()
  mkdir -p "$work/$pkg" && tar xf "$work/dl/$orig" -C "$work/$pkg"
  dir=$(find "$work/$pkg" -mindepth 1 -maxdepth 1 -type d | head -1)
  tar xf "$work/dl/$debian" -C "$dir"
  [ -f "$dir/debian/patches/series" ] && mapfile -t series < <(grep -v '^\s*#' "$dir/debian/patches/series")
  for p in "${series[@]}"; do
    [ -n "$p" ] || continue
    patch -d "$dir" -p1 -s <"$dir/debian/patches/$p" || {
      echo "build_tsan_fastdds: Debian's patch $p does not apply to $pkg" >&2
      exit 1
    }
  done
  unpacked_dir=$dir
}
unpack fastcdr fastcdr_1.0.26.orig.tar.gz fastcdr_1.0.26-1.debian.tar.xz
cdr_dir=$unpacked_dir
unpack fastdds fastdds_2.9.1+ds.orig.tar.xz fastdds_2.9.1+ds-1+deb12u2.debian.tar.xz
dds_dir=$unpacked_dir

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
flags="-fsanitize=thread -O1 -g1 -fno-omit-frame-pointer"
common=(-DCMAKE_BUILD_TYPE=None -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags"
  -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread
  -DCMAKE_INSTALL_PREFIX="$prefix" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_INSTALL_RPATH="$prefix/lib"
  -DBUILD_SHARED_LIBS=ON -DEPROSIMA_BUILD_TESTS=OFF -DBUILD_DOCUMENTATION=OFF "${launcher[@]}")
fail() {
  echo "build_tsan_fastdds: step $1 failed; the end of $work/$1.log:" >&2
  tail -n 30 "$work/$1.log" >&2
  exit 1
}
jobs=${ECOMPASS_JOBS:-$(nproc)}
export CC=clang CXX=clang++

cmake -S "$cdr_dir" -B "$work/build-cdr" "${common[@]}" >"$work/cdr-configure.log" 2>&1 || fail cdr-configure
cmake --build "$work/build-cdr" -j"$jobs" >"$work/cdr-build.log" 2>&1 || fail cdr-build
cmake --install "$work/build-cdr" >/dev/null
# Debian's configuration of Fast DDS (debian/rules): DDS Security on, C++17.
cmake -S "$dds_dir" -B "$work/build-dds" "${common[@]}" -DSECURITY=ON -DFORCE_CXX=17 \
  -DLIB_INSTALL_DIR="$prefix/lib" -DCOMPILE_TOOLS=OFF -DCOMPILE_EXAMPLES=OFF >"$work/dds-configure.log" 2>&1 || fail dds-configure
cmake --build "$work/build-dds" -j"$jobs" >"$work/dds-build.log" 2>&1 || fail dds-build
cmake --install "$work/build-dds" >/dev/null
rm -rf "$work"
touch "$prefix/.complete"
