#!/usr/bin/env bash
# Installs what stepstack and its tests need, once: MuJoCo 2.2 (library and
# header), libclang for bindgen, OSMesa for off-screen rendering, ffmpeg for
# video; for the C plugin's tests a C compiler, valgrind, MuJoCo's own viewer
# (mujoco-simulate) with Mesa's GL under Xvfb, and a Python venv (.venv) with
# the PyPI `mujoco` wheel. Safe to run again: it does nothing when
# everything is there.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(libmujoco-dev libclang-dev libosmesa6 libosmesa6-dev ffmpeg fonts-dejavu-core
  gcc libc6-dev valgrind libmujoco-samples libglfw3 libgl1-mesa-dri xvfb xauth python3 python3-venv)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ "$(id -u)" -eq 0 ]; then
  as_root=()
elif command -v sudo >/dev/null 2>&1; then
  as_root=(sudo)
else
  as_root=(false)
fi

if [ ${#missing[@]} -gt 0 ]; then
  if [ "${as_root[*]}" = false ]; then
    echo "error: installing ${missing[*]} needs root; run this script as root or install sudo" >&2
    exit 1
  fi
  echo "stepstack: installing Debian packages: ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  "${as_root[@]}" apt-get update -qq
  "${as_root[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# The Python host's plant: the PyPI wheel (it bundles its own, newer MuJoCo)
# in a venv of the project, made with Debian's Python.
wheel="mujoco==4.0.1"
python=/usr/bin/python3
[ -x "$python" ] || python=python3
if ! .venv/bin/python -c "import mujoco, numpy" 2>/dev/null; then
  echo "stepstack: making .venv with the PyPI wheel $wheel" >&2
  "$python" -m venv .venv
  .venv/bin/pip install -q "$wheel"
fi
