#!/usr/bin/env bash
# Installs what the aarch64 cross build needs on a Debian 12 (amd64) machine, beside the host packages of
# scripts/install-deps.sh, without ever removing one of them. Idempotent: re-running is cheap.
#
# 1. apt (arm64 as a foreign architecture): the cross compiler, qemu-user-static, and the arm64 *runtime*
#    libraries (Multi-Arch: same, so they co-install with the amd64 ones; `--no-remove` makes apt abort
#    rather than trade a host package for an arm64 one).
# 2. The arm64 *-dev* packages of OpenCV, OctoMap and AprilTag do NOT co-install with the amd64 ones:
#    OctoMap's and AprilTag's CMake configs sit at one path in /usr/share with arch-specific contents, and
#    the OpenCV component -dev packages pull libopencv-highgui-dev -> imgcodecs-dev -> libgdal-dev, which
#    conflict with their amd64 twins (apt removes the host's libopencv-dev and libpcl-dev to make room).
#    So they are downloaded (apt-get download) and unpacked (dpkg-deb -x) into a private prefix,
#    $HOLOSCENE_AARCH64_PREFIX (default /opt/holoscene-aarch64), that the toolchain file searches first.
#    PCL is left out: the embedded build is configured with HOLOSCENE_WITH_PCL=OFF.
set -euo pipefail

PREFIX=${HOLOSCENE_AARCH64_PREFIX:-/opt/holoscene-aarch64}
HOST_PACKAGES=(crossbuild-essential-arm64 qemu-user-static cmake ninja-build ccache libeigen3-dev)
OPENCV_MODULES=(core imgproc calib3d features2d objdetect ml dnn flann)
RUNTIME_PACKAGES=(libgtest-dev liboctomap1.9 libapriltag3 libgomp1)
for m in "${OPENCV_MODULES[@]}"; do RUNTIME_PACKAGES+=("libopencv-$m""406"); done
# Unpacked into $PREFIX: OpenCV's config checks that every module's library exists, so all of them.
UNPACK_PACKAGES=(liboctomap-dev liboctomap1.9 libapriltag-dev libapriltag3)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

updated=0
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  echo "[install-deps-aarch64] dpkg --add-architecture arm64"
  $SUDO dpkg --add-architecture arm64
  $SUDO apt-get update -qq
  updated=1
fi

missing=()
for pkg in "${HOST_PACKAGES[@]}"; do installed "$pkg" || missing+=("$pkg"); done
for pkg in "${RUNTIME_PACKAGES[@]}"; do installed "$pkg:arm64" || missing+=("$pkg:arm64"); done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[install-deps-aarch64] apt-get install --no-remove: ${missing[*]}"
  [ "$updated" -eq 1 ] || $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends --no-remove "${missing[@]}"
else
  echo "[install-deps-aarch64] cross toolchain, qemu and arm64 runtime libraries already installed"
fi

# The -dev packages into $PREFIX, at the versions apt would install (the stamp records them).
mapfile -t opencv_pkgs < <(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts \
  --no-breaks --no-replaces --no-enhances libopencv-dev:arm64 | grep -E '^libopencv' | sort -u)
names=()
for pkg in "${opencv_pkgs[@]}" "${UNPACK_PACKAGES[@]}"; do names+=("${pkg%:arm64}:arm64"); done
# one apt-cache call for all (each call reads the whole cache): "name:arm64=version" per line
mapfile -t want < <(apt-cache policy "${names[@]}" | awk '/^[^ ].*:$/ {p = substr($1, 1, length($1) - 1)}
  /Candidate:/ {print p "=" $2}' | sort -u)
stamp="$PREFIX/.packages"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$(printf '%s\n' "${want[@]}")" ]; then
  echo "[install-deps-aarch64] arm64 -dev packages already unpacked in $PREFIX"
  exit 0
fi
echo "[install-deps-aarch64] unpacking ${#want[@]} arm64 packages into $PREFIX"
debs=$(mktemp -d)
chmod 755 "$debs"  # apt-get download runs as _apt
chown _apt "$debs" 2>/dev/null || true
trap 'rm -rf "$debs"' EXIT
(cd "$debs" && apt-get download -qq "${want[@]}")
$SUDO rm -rf "$PREFIX"
$SUDO mkdir -p "$PREFIX"
for deb in "$debs"/*.deb; do $SUDO dpkg-deb -x "$deb" "$PREFIX"; done
printf '%s\n' "${want[@]}" | $SUDO tee "$stamp" >/dev/null
