#!/usr/bin/env bash
# Installs the package and what it needs on a fresh machine: the X11/GL shared libraries that
# gmsh's PyPI wheel links even headless (Debian/Ubuntu, when missing), then the Python package.
set -euo pipefail
cd "$(dirname "$0")"
if command -v apt-get >/dev/null 2>&1 && ! ldconfig -p 2>/dev/null | grep -q libGLU.so.1; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends libglu1-mesa libgl1 libxrender1 libxcursor1 \
    libxfixes3 libxext6 libxft2 libfontconfig1 libxinerama1 libx11-6 libgomp1 >/dev/null
fi
python3 -m pip install --quiet -e ".[test]"
