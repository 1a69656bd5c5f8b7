#!/usr/bin/env bash
# Install the Debian packages Vantage needs, only those that are missing (a no-op in well under a second otherwise):
# EGL + Mesa for headless MuJoCo rendering (software llvmpipe without a GPU), OSMesa as a fallback,
# and venv support for the system Python.
set -euo pipefail
packages=(libegl1 libgl1-mesa-dri libegl-mesa0 libosmesa6 libglib2.0-0)
python_bin="${1:-python3}"
missing=()
for pkg in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ! "$python_bin" -c "import venv, ensurepip" >/dev/null 2>&1; then
  missing+=(python3-venv)
fi
[ ${#missing[@]} -eq 0 ] && exit 0
echo "installing system packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "error: need root (or sudo) to apt-get install ${missing[*]}" >&2; exit 1; }
  SUDO=sudo
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
