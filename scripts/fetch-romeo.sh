#!/usr/bin/env bash
# Fetches Romeo's URDF and meshes (Aldebaran's romeo_description, BSD, as packaged in
# example-robot-data 6.0.0 on PyPI; see mjcf/urdf/romeo/README.md) into a folder and prints the
# path of romeo_small.urdf. Only PyPI is contacted (through pip); the wheel (131 MB) and the
# URDF are checked against the checksums we tested.
#   bash scripts/fetch-romeo.sh [FOLDER]     (default: target/example-robot-data)
set -euo pipefail

version=6.0.0
wheel_sha256=424092a8093411ac2cd4ccc0572382bfc6b5eb4833aa984ef5e671dd67cd0a6e
urdf_sha256=0b1427d2b6055863475e29aad9e424306b4e9e767c39aa971782aa8c8170e9d5
dest="${1:-$(cd "$(dirname "$0")/.." && pwd)/target/example-robot-data}"
urdf="$dest/example-robot-data/robots/romeo_description/urdf/romeo_small.urdf"

check() { # FILE SHA256
  local got
  got=$(sha256sum "$1" | cut -d' ' -f1)
  if [ "$got" != "$2" ]; then
    echo "error: $1 has sha256 $got, not the $2 we tested" >&2
    exit 1
  fi
}

if [ -f "$urdf" ]; then
  check "$urdf" "$urdf_sha256"
  echo "$urdf"
  exit 0
fi
if ! python3 -m pip --version >/dev/null 2>&1; then
  echo "error: this needs python3 with pip (Debian: apt-get install python3-pip)" >&2
  exit 1
fi
download=$(mktemp -d)
trap 'rm -rf "$download"' EXIT
echo "stepstack: downloading example-robot-data $version from PyPI (131 MB)" >&2
python3 -m pip download "example-robot-data==$version" --no-deps --only-binary=:all: --quiet -d "$download" >&2
wheel="$download/example_robot_data-$version-0-py3-none-any.whl"
check "$wheel" "$wheel_sha256"
mkdir -p "$dest"
# The wheel keeps the package under cmeel.prefix/share/; keep example-robot-data/robots/...
# so that the URDF's package://example-robot-data/... mesh paths resolve beside it.
python3 - "$wheel" "$dest" <<'PY'
import os, sys, zipfile
wheel, dest = sys.argv[1], sys.argv[2]

def open_target(dest, target):
    path = os.path.join(dest, target)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    return open(path, "wb")

prefix = "cmeel.prefix/share/"
with zipfile.ZipFile(wheel) as z:
    for name in z.namelist():
        keep = name.startswith(prefix + "example-robot-data/robots/romeo_description/")
        if keep or name.endswith(".dist-info/licenses/LICENSE"):
            target = name[len(prefix):] if keep else "example-robot-data/LICENSE"
            with z.open(name) as source, open_target(dest, target) as out:
                out.write(source.read())
PY
check "$urdf" "$urdf_sha256"
echo "$urdf"
