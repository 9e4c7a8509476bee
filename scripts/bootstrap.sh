#!/usr/bin/env bash
# One idempotent set-up for a fresh Debian 12 (bookworm) machine:
#   the system packages in SYSTEM_PACKAGES below (Mesa's lavapipe >= 24.3 from bookworm-backports,
#   on the mirror this machine's apt already uses), then a .venv at the repository root with
#   `pip install -e .[dev]` pinned by constraints.txt, then a check that the compiled libraries load
#   and that Vulkan has a device.  Each part is skipped when it is already in place.  Safe to run again.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"

# Every system package the project loads, and why.  Found with `ldd` over the .so files of the
# wheels in .venv (sapien, open3d, opencv, scipy, ...) on a bare Debian 12, plus what they dlopen
# at run time (the Vulkan loader and its ICD).  README.md, "Set-up", names the same list.
SYSTEM_PACKAGES=(
  mesa-vulkan-drivers  # lavapipe: the CPU Vulkan driver SAPIEN renders with (>= 24.3, bookworm-backports)
  libvulkan1           # the Vulkan loader, dlopened by SAPIEN
  libegl1              # libEGL.so.1, linked by open3d
  libgl1               # libGL.so.1, linked by open3d
  libx11-6             # libX11.so.6, linked by sapien and open3d
  libusb-1.0-0         # libusb-1.0.so.0, linked by open3d
  libglib2.0-0         # libglib-2.0 and libgthread-2.0, linked by opencv-python, the GUI build that
  libsm6               #   sapien depends on (the venv swaps it for the headless build; a plain
  libice6              #   `pip install ppsframework` keeps it), with libSM.so.6 and libICE.so.6
  libstdc++6           # the C++ runtime of every compiled wheel
  libgcc-s1
  zlib1g
  python3-venv         # python3 -m venv
)
# The same needs as shared libraries, for a system without apt.
SONAMES="libvulkan.so.1 (with a Vulkan driver: Mesa lavapipe >= 24.3), libEGL.so.1, libGL.so.1, libX11.so.6, libusb-1.0.so.0, libglib-2.0.so.0, libgthread-2.0.so.0, libSM.so.6, libICE.so.6, libstdc++.so.6, libgcc_s.so.1, libz.so.1, Python's venv module"
MESA_MIN=24.3

SUDO=""
if [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1; then SUDO="sudo"; fi

pkg_version() {
  dpkg-query -W -f='${Status} ${Version}\n' "$1" 2>/dev/null | awk '$3 == "installed" {print $4}'
}

pkg_ok() {  # installed, and for Mesa new enough
  local v
  v=$(pkg_version "$1")
  [ -n "$v" ] || return 1
  [ "$1" != mesa-vulkan-drivers ] || dpkg --compare-versions "$v" ge "$MESA_MIN"
}

enable_backports() {
  # bookworm-backports on the mirror this machine's apt already uses (a local mirror or proxy keeps working).
  grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/ && return 0
  local found uri signed_by opts="" line
  if found=$(python3 scripts/debian_mirror.py --suite bookworm); then
    uri=$(printf '%s' "$found" | cut -f1)
    signed_by=$(printf '%s' "$found" | cut -f2)
  else
    uri="http://deb.debian.org/debian"
    signed_by=""
    echo "bootstrap: no bookworm main source found in /etc/apt; using $uri" >&2
  fi
  [ -z "$signed_by" ] || opts="[signed-by=$signed_by] "
  line="deb ${opts}${uri} bookworm-backports main"
  echo "bootstrap: adding /etc/apt/sources.list.d/bookworm-backports.list: $line"
  echo "$line" | $SUDO tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
}

if command -v dpkg-query >/dev/null 2>&1; then
  missing=()
  for p in "${SYSTEM_PACKAGES[@]}"; do pkg_ok "$p" || missing+=("$p"); done
  if [ "${#missing[@]}" -eq 0 ]; then
    echo "bootstrap: system packages present (mesa-vulkan-drivers $(pkg_version mesa-vulkan-drivers))"
  elif [ "$(id -u)" -ne 0 ] && [ -z "$SUDO" ]; then
    echo "bootstrap: not root and no sudo; as root, install: ${missing[*]}" \
         "(mesa-vulkan-drivers >= $MESA_MIN from bookworm-backports)" >&2
    exit 1
  else
    echo "bootstrap: installing system packages: ${missing[*]}"
    codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
    [ "$codename" != bookworm ] || enable_backports
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    log=$(mktemp)
    apt_install() {  # quiet, but a failure shows apt's own words
      $SUDO apt-get install -y -qq --no-install-recommends "$@" >"$log" 2>&1 || { tail -20 "$log" >&2; exit 1; }
    }
    # One apt call, from backports on bookworm: the EGL/GL side of Mesa (what libegl1 and libgl1
    # pull in) then comes at the Vulkan driver's version, not bookworm's 22.x beside a 25.x.
    if [ "$codename" = bookworm ]; then
      apt_install -t bookworm-backports "${missing[@]}"
    else
      apt_install "${missing[@]}"
    fi
    rm -f "$log"
    for p in "${SYSTEM_PACKAGES[@]}"; do
      pkg_ok "$p" && continue
      echo "bootstrap: $p is still missing (installed: '$(pkg_version "$p")'; mesa-vulkan-drivers must be" \
           ">= $MESA_MIN, for SAPIEN 3 needs VK_KHR_external_semaphore_fd)" >&2
      exit 1
    done
  fi
else
  echo "bootstrap: no dpkg/apt; make sure these are installed: $SONAMES" >&2
fi
if command -v dpkg-query >/dev/null 2>&1; then
  mesa_versions=$(for p in mesa-vulkan-drivers mesa-libgallium libgl1-mesa-dri libegl-mesa0 libglx-mesa0 libgbm1; do
                    pkg_version "$p"; done | sort -u)
  if [ "$(printf '%s\n' "$mesa_versions" | grep -c .)" -gt 1 ]; then
    echo "bootstrap: note: Mesa packages of more than one version are installed ($(echo $mesa_versions));" \
         "on bookworm: apt-get install -t bookworm-backports libgl1-mesa-dri libegl-mesa0 libglx-mesa0 libgbm1" >&2
  fi
fi

PY=${PYTHON:-python3}
stamp=.venv/.bootstrap-stamp
if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv"
  "$PY" -m venv .venv
fi
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ constraints.txt -nt "$stamp" ]; then
  echo "bootstrap: installing the project into .venv (versions pinned by constraints.txt)"
  .venv/bin/python -m pip install -q -c constraints.txt --upgrade pip setuptools wheel
  .venv/bin/python -m pip install -q -c constraints.txt -e ".[dev]"
  # sapien depends on opencv-python (GUI build); the project relies on the headless build.
  # Remove the GUI wheel and reinstall the headless one so `cv2` resolves to it.
  if .venv/bin/python -m pip show -q opencv-python >/dev/null 2>&1; then
    .venv/bin/python -m pip uninstall -q -y opencv-python
    .venv/bin/python -m pip install -q -c constraints.txt --force-reinstall --no-deps opencv-python-headless
  fi
  # The compiled libraries load, and Vulkan has a device: a missing system library is named here.
  if ! .venv/bin/python - <<'EOF'
import cv2, open3d, sapien, scipy.linalg  # noqa: F401  (each links system libraries)
summary = sapien.render.get_device_summary()
if "Supported: 1" not in summary:
    raise SystemExit("no Vulkan device SAPIEN can render with:\n" + summary)
EOF
  then
    echo "bootstrap: the libraries above did not load; what the wheels link and this system lacks:" >&2
    # (the wheels' own optional parts, CUDA, torch and TensorFlow ops, the denoiser, are left out)
    find .venv/lib -name '*.so*' -type f -exec ldd {} + 2>/dev/null | grep 'not found' | sort -u \
      | grep -v -E 'cuda|torch|c10|tensorflow|tbb|OpenImageDenoise|Open3D|svulkan2|sapien|quadmath' >&2 || true
    exit 1
  fi
  touch "$stamp"
else
  echo "bootstrap: .venv up to date"
fi
