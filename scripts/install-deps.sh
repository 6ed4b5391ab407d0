#!/usr/bin/env bash
# Install the Debian packages myoscale builds against (run once per machine).
#   Eigen 3, SuiteSparse (CHOLMOD, UMFPACK), OpenBLAS (CHOLMOD factorizes ~15x
#   faster on it than on the reference BLAS), Catch2 for the C++ unit tests.
set -euo pipefail
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
    g++ make libeigen3-dev libsuitesparse-dev libopenblas-dev catch2 >/dev/null
echo "myoscale: Debian build dependencies installed"
