#!/usr/bin/env bash
# Install the Debian packages Vantage needs, only those that are missing (a no-op in well under a second otherwise):
# EGL + Mesa for headless MuJoCo rendering (software llvmpipe without a GPU), OSMesa as a fallback,
# and venv support for the system Python. Debian's chromium (headless: the report's browser test) is
# installed too when it can be; where it cannot, the setup goes on and that test is skipped, saying why.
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
want_chromium=0
command -v chromium >/dev/null || command -v chromium-browser >/dev/null || want_chromium=1
[ ${#missing[@]} -eq 0 ] && [ $want_chromium -eq 0 ] && exit 0
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null; then
    [ ${#missing[@]} -eq 0 ] && { echo "note: chromium not installed (needs root): the browser test will be skipped"; exit 0; }
    echo "error: need root (or sudo) to apt-get install ${missing[*]}" >&2
    exit 1
  fi
  SUDO=sudo
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing system packages: ${missing[*]}"
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
if [ $want_chromium -eq 1 ]; then
  echo "installing chromium (headless, for the report's browser test)"
  $SUDO apt-get install -y -qq --no-install-recommends chromium \
    || echo "note: chromium could not be installed: the browser test will be skipped"
fi
