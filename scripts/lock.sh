#!/usr/bin/env bash
# Refresh constraints.txt, the exact versions `make run` and `make test` install: resolve
# pyproject.toml's loose ranges afresh in a throw-away venv and write what got installed.
# Run it as `make lock`, look at the diff, re-run the tests, commit.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"${PYTHON:-python3}" -m venv "$tmp/venv"
"$tmp/venv/bin/python" -m pip install -q --upgrade pip setuptools wheel
# Built from a copy, so that no build/ or egg-info is left in the checkout.
mkdir "$tmp/src"
cp -r pyproject.toml README.md conf ppsframework plugins actions "$tmp/src/"
"$tmp/venv/bin/python" -m pip install -q "$tmp/src[dev]"
{
  echo "# The exact versions the set-up installs (pip install -c constraints.txt); pyproject.toml keeps"
  echo "# the loose ranges for those who install ppsframework as a library.  Refreshed by \`make lock\`"
  echo "# on $(date -u +%Y-%m-%d) with $("$tmp/venv/bin/python" -c 'import platform; print("Python", platform.python_version())')."
  "$tmp/venv/bin/python" -m pip freeze --all | grep -v -i -E '^ppsframework( |==|$)' | LC_ALL=C sort -f
} > constraints.txt.new
mv constraints.txt.new constraints.txt
echo "lock: wrote constraints.txt ($(grep -vc '^#' constraints.txt) distributions)"
