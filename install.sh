#!/usr/bin/env bash
# Installs the package and what it needs on a fresh machine: the X11/GL shared libraries that
# gmsh's PyPI wheel links even headless, and SuiteSparse's headers for CHOLMOD (Debian/Ubuntu, when
# missing), then the Python package with scikit-sparse. Without SuiteSparse the reference falls back
# to scipy's SuperLU (slower, same answers).
set -euo pipefail
cd "$(dirname "$0")"
apt_get() {
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}
if command -v apt-get >/dev/null 2>&1; then
  need=()
  ldconfig -p 2>/dev/null | grep -q libGLU.so.1 || need+=(libglu1-mesa libgl1 libxrender1 libxcursor1 \
    libxfixes3 libxext6 libxft2 libfontconfig1 libxinerama1 libx11-6 libgomp1)
  [ -f /usr/include/suitesparse/cholmod.h ] || need+=(libsuitesparse-dev)
  if [ ${#need[@]} -gt 0 ]; then apt_get "${need[@]}" || echo "install.sh: apt-get failed; continuing" >&2; fi
fi
python3 -m pip install --quiet -e ".[test]"
if ! python3 -c "import sksparse.cholmod" 2>/dev/null; then
  python3 -m pip install --quiet "scikit-sparse>=0.4.12,<0.5" \
    || echo "install.sh: scikit-sparse (CHOLMOD) not installed; the reference uses SuperLU" >&2
fi
