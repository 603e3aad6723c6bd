#!/usr/bin/env bash
# Installs everything holoscene needs on a fresh Debian 12 machine. Idempotent: re-running is cheap.
set -euo pipefail

APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev liboctomap-dev libpcl-dev libapriltag-dev libgtest-dev
  libopencv-contrib-dev  # RGB-D odometry (cv::rgbd) for sequences without ground-truth poses
)
PIP_PACKAGES=(
  "pybind11>=2.12" "scikit-build-core>=0.10" numpy opencv-python-headless
  tqdm pytest scikit-image pyoctomap small_gicp pyyaml build networkx pybind11-stubgen onnx hypothesis
  rosbags spark-dsg evo
  pgmpy  # test peer of the context model's Chow-Liu tree
  scipy motmetrics filterpy rich
  dask distributed  # holoscene batch (extra "batch": dask[distributed])
  matplotlib  # holoscene demo's report figures (networkx, above, lays out its scene graph)
  rerun-sdk  # --rerun live view (extra "rerun")
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
PY=${PYTHON:-python3}

# Debian's own python3 needs its headers and pip from apt; a pyenv/venv interpreter brings both.
if ! command -v "$PY" >/dev/null 2>&1; then
  APT_PACKAGES+=(python3 python3-dev python3-pip)
else
  "$PY" -c 'import sysconfig, os, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
    || APT_PACKAGES+=(python3-dev)
  "$PY" -m pip --version >/dev/null 2>&1 || APT_PACKAGES+=(python3-pip)
fi
# Debian marks its python3 "externally managed" (PEP 668); holoscene installs into it on purpose.
export PIP_BREAK_SYSTEM_PACKAGES=1

missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[install-deps] apt-get install: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "[install-deps] Debian packages already installed"
fi

if ! "$PY" - "${PIP_PACKAGES[@]}" <<'PYEOF'
import sys
from importlib import metadata
import re
names = [re.split(r"[<>=!~[]", p)[0] for p in sys.argv[1:]]  # a name with extras checks its base package
missing = []
for n in names:
    try:
        metadata.version(n)
    except metadata.PackageNotFoundError:
        missing.append(n)
sys.exit(1 if missing else 0)
PYEOF
then
  echo "[install-deps] pip install: ${PIP_PACKAGES[*]}"
  "$PY" -m pip install -q "${PIP_PACKAGES[@]}"
else
  echo "[install-deps] Python packages already installed"
fi

# Tracking peers (issue 17): norfair pins numpy<2 and trackeval wants opencv-python (which would shadow
# opencv-python-headless); both work with what is installed, so they go in without their declared dependencies.
for pkg in norfair==2.3.0 trackeval==1.3.0; do
  if ! "$PY" -c "from importlib import metadata; metadata.version('${pkg%%==*}')" >/dev/null 2>&1; then
    echo "[install-deps] pip install --no-deps $pkg"
    "$PY" -m pip install -q --no-deps "$pkg"
  fi
done

# atheris (fuzz harnesses, `make fuzz`, the fuzz smoke test) ships binary wheels for few platforms (Linux x86-64);
# elsewhere it needs clang to build, so a failure here skips the fuzz smoke test instead of stopping.
if ! "$PY" -c "import atheris" >/dev/null 2>&1; then
  "$PY" -m pip install -q atheris || echo "[install-deps] atheris not installed: fuzz smoke test will be skipped"
fi
