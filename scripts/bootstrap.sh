#!/usr/bin/env bash
# One idempotent set-up for a fresh Debian 12 (bookworm) machine:
#   system packages: Vulkan loader, Mesa's lavapipe >= 24.3 from bookworm-backports, libusb
#   a .venv at the repository root with `pip install -e .[dev]`
# Each part is skipped when it is already in place.  Safe to run again.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "bootstrap: not root and no sudo; install as root: mesa-vulkan-drivers (>= 24.3, bookworm-backports), libvulkan1, libusb-1.0-0" >&2
  fi
fi

mesa_version() {
  dpkg-query -W -f='${Status} ${Version}\n' mesa-vulkan-drivers 2>/dev/null \
    | awk '$3 == "installed" {print $4}'
}

mesa_ok() {
  local v
  v=$(mesa_version)
  [ -n "$v" ] && dpkg --compare-versions "$v" ge 24.3
}

pkg_ok() {
  dpkg-query -W -f='${Status}\n' "$1" 2>/dev/null | grep -q "install ok installed"
}

need_system=0
mesa_ok || need_system=1
pkg_ok libvulkan1 || need_system=1
pkg_ok libusb-1.0-0 || need_system=1

if [ "$need_system" -eq 1 ]; then
  if command -v apt-get >/dev/null 2>&1; then
    codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
    if [ "$codename" = "bookworm" ] && ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
      echo "bootstrap: enabling bookworm-backports"
      echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
    fi
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    if [ "$codename" = "bookworm" ]; then
      $SUDO apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers
    else
      $SUDO apt-get install -y -qq mesa-vulkan-drivers
    fi
    $SUDO apt-get install -y -qq libvulkan1 libusb-1.0-0
    mesa_ok || { echo "bootstrap: mesa-vulkan-drivers $(mesa_version) is older than 24.3; SAPIEN 3 needs VK_KHR_external_semaphore_fd" >&2; exit 1; }
  else
    echo "bootstrap: no apt-get; install a Vulkan driver (Mesa lavapipe >= 24.3), the Vulkan loader and libusb-1.0 yourself" >&2
  fi
else
  echo "bootstrap: system packages present (mesa-vulkan-drivers $(mesa_version))"
fi

PY=${PYTHON:-python3}
stamp=.venv/.bootstrap-stamp
if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv"
  "$PY" -m venv .venv
fi
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "bootstrap: installing the project into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e ".[dev]"
  # sapien depends on opencv-python (GUI build); the project relies on the headless build.
  # Remove the GUI wheel and reinstall the headless one so `cv2` resolves to it.
  if .venv/bin/python -m pip show -q opencv-python >/dev/null 2>&1; then
    .venv/bin/python -m pip uninstall -q -y opencv-python
    .venv/bin/python -m pip install -q --force-reinstall --no-deps "$(.venv/bin/python -c 'import importlib.metadata as m; print("opencv-python-headless==" + m.version("opencv-python-headless"))')"
  fi
  touch "$stamp"
else
  echo "bootstrap: .venv up to date"
fi
