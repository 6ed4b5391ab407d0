#!/usr/bin/env bash
# Developer build: compile the extension into python/myoscale (no pip install)
# plus the C++ tests, so that `PYTHONPATH=python pytest` runs the working tree.
#   bash scripts/dev-build.sh && PYTHONPATH=python python -m pytest tests/python
set -euo pipefail
cd "$(dirname "$0")/.."
build=${BUILD_DIR:-build/dev}
gen=()
if command -v ninja >/dev/null 2>&1; then gen=(-G Ninja); fi
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" "${gen[@]}" -DMYOSCALE_INPLACE=ON -DMYOSCALE_BUILD_TESTS=ON \
        -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build "$build" -j "${JOBS:-2}"
