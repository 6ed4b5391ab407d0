#!/usr/bin/env bash
# Install the Debian packages myoscale builds against (run once per machine).
#   Eigen 3, SuiteSparse (CHOLMOD, UMFPACK), OpenBLAS (CHOLMOD factorizes ~15x
#   faster on it than on the reference BLAS), Catch2 for the C++ unit tests,
#   python3-venv and python3-dev: Debian 12's Python refuses `pip install` outside a
#   virtual environment (PEP 668, "externally-managed-environment"), so README.md's
#   commands create one (`python3 -m venv .venv`), and the extension needs Python.h.
#   ccache: builds reuse compiled objects when CMAKE_CXX_COMPILER_LAUNCHER=ccache (.ci/run sets it; CI builds the extension twice).
set -euo pipefail
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
    g++ make libeigen3-dev libsuitesparse-dev libopenblas-dev catch2 \
    python3-venv python3-dev ccache >/dev/null
echo "myoscale: Debian build dependencies installed"
