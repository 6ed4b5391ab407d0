#!/usr/bin/env bash
# Run every test: the C++ unit tests (Catch2, through ctest) and the Python
# tests (pytest, against the installed myoscale package).
#   bash scripts/test.sh            # all tests
#   bash scripts/test.sh -k fhn     # extra arguments go to pytest
# Python: the active virtual environment's, else ./.venv's (README.md's commands make
# it), else python3 on PATH. pytest finding no tests (exit status 5) is a failure.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -n "${VIRTUAL_ENV:-}" ] && [ -x "$VIRTUAL_ENV/bin/python" ]; then
  py=$VIRTUAL_ENV/bin/python
elif [ -x .venv/bin/python ]; then
  py=$PWD/.venv/bin/python
  export PATH="$PWD/.venv/bin:$PATH"  # its cmake and ninja (the [test] extra)
else
  py=$(command -v python3 || command -v python)
fi
echo "== test.sh: python $py ($("$py" -c 'import sys; print(sys.version.split()[0])'))"
build=build/ctest
gen=()
if command -v ninja >/dev/null 2>&1; then gen=(-G Ninja); fi
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" "${gen[@]}" -DMYOSCALE_BUILD_TESTS=ON -DMYOSCALE_BUILD_PYTHON=OFF \
        -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build "$build" -j "${JOBS:-$(nproc)}"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"
status=0
"$py" -m pytest "$@" || status=$?
if [ "$status" -eq 5 ]; then
  echo "test.sh: pytest collected no tests (exit status 5): that is a failure, not a pass" >&2
fi
exit "$status"
