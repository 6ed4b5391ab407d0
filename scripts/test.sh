#!/usr/bin/env bash
# Run every test: the C++ unit tests (Catch2, through ctest) and the Python
# tests (pytest, against the installed myoscale package).
#   bash scripts/test.sh            # all tests
#   bash scripts/test.sh -k fhn     # extra arguments go to pytest
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/ctest
gen=()
if command -v ninja >/dev/null 2>&1; then gen=(-G Ninja); fi
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" "${gen[@]}" -DMYOSCALE_BUILD_TESTS=ON -DMYOSCALE_BUILD_PYTHON=OFF \
        -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build "$build" -j "$(nproc)"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"
python -m pytest "$@"
