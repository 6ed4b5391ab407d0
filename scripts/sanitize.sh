#!/usr/bin/env bash
# Sanitizer job (CI, `.ci/run`): AddressSanitizer + UndefinedBehaviorSanitizer at -O1.
#   1. build the extension and a fast subset of the C++ tests with -DMYOSCALE_SANITIZE=ON
#      into build/asan (the installed package and build/dev are not touched);
#   2. ctest on that subset;
#   3. pytest's bad-input, reliability and concurrency modules (those that exist) against
#      the sanitized extension: build/asan/pkg holds a copy of python/myoscale plus the ASan
#      _core*.so, put first on PYTHONPATH; libasan is LD_PRELOADed into Python.
# Any sanitizer report fails the job (halt_on_error, and the logs are checked for reports).
#   bash scripts/sanitize.sh                        # from the venv that has numpy, pytest
#   SANITIZE_CPP_TESTS="test_crossings" bash scripts/sanitize.sh   # another C++ subset
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=${SANITIZE_BUILD_DIR:-build/asan}
py=${PYTHON:-python3}
command -v "$py" >/dev/null 2>&1 || py=python
py=$("$py" -c "import sys; print(sys.executable)")  # the interpreter itself, not a shim script
start=$(date +%s)
# A full ASan build and run of every C++ test takes more than CI's budget on 2 cores;
# these cover the excitation, chemistry, cross-bridge and signal kernels in ~1 min.
cpp_tests=${SANITIZE_CPP_TESTS:-"test_crossings test_fitzhugh_nagumo test_hodgkin_huxley test_calcium test_motor_units test_huxley test_meshfree"}
# test_bad_input.py, test_reliability.py, test_concurrency.py and their per-area parts
# (test_bad_input_chemistry.py, ...): every file matching one of these patterns.
py_patterns=(test_bad_input test_reliability test_concurrency)

# Python leaks by design (interned objects, module state): leak checking stays off.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
libasan=$(gcc -print-file-name=libasan.so)
[ -e "$libasan" ] || { echo "sanitize: libasan.so not found (gcc -print-file-name=libasan.so)" >&2; exit 1; }
# libstdc++ is preloaded too: python does not link it, and ASan's __cxa_throw
# interceptor resolves the real function when it starts, before the extension
# loads libstdc++ ("CHECK failed: ... real___cxa_throw != 0" on the first C++ exception).
libstdcxx=$(gcc -print-file-name=libstdc++.so)
[ -e "$libstdcxx" ] || { echo "sanitize: libstdc++.so not found (gcc -print-file-name=libstdc++.so)" >&2; exit 1; }

if ! "$py" -c "import pybind11" 2>/dev/null; then  # a build requirement, not installed by pip install .
  "$py" -m pip install --quiet "pybind11>=2.12"
fi
gen=()
if command -v ninja >/dev/null 2>&1; then gen=(-G Ninja); fi
if [ ! -f "$build/CMakeCache.txt" ]; then
  # RelWithDebInfo with its flags replaced: -O1 from MYOSCALE_SANITIZE, no -g (compile
  # time), and pybind11 then neither strips the module nor links it with LTO.
  cmake -S . -B "$build" "${gen[@]}" -DMYOSCALE_SANITIZE=ON -DMYOSCALE_BUILD_TESTS=ON \
        -DMYOSCALE_BUILD_PYTHON=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-DNDEBUG" \
        -DPython_EXECUTABLE="$py" >/dev/null
fi
# shellcheck disable=SC2086
cmake --build "$build" -j "${JOBS:-$(nproc)}" --target _core $cpp_tests
echo "== sanitize: build done after $(( $(date +%s) - start )) s"

log=$build/sanitize.log
: > "$log"
check_log() {  # belt and braces: a report that did not change an exit status still fails
  if grep -Eq "^SUMMARY: (AddressSanitizer|UndefinedBehaviorSanitizer)|runtime error:" "$log"; then
    echo "sanitize: FAILED, sanitizer report in $1 (full log: $log):" >&2
    grep -E -m 5 "ERROR: AddressSanitizer|runtime error:|^SUMMARY:" "$log" >&2
    exit 1
  fi
}

# (a) C++ tests; tests of executables outside the subset are listed as *_NOT_BUILT-<hash>.
ctest_args=(--test-dir "$build" --output-on-failure -j "$(nproc)" -E "_NOT_BUILT")
n=$(ctest "${ctest_args[@]}" -N | awk '/^Total Tests:/ {print $3}')
[ "${n:-0}" -gt 0 ] || { echo "sanitize: ctest found no tests in $build" >&2; exit 1; }
ctest "${ctest_args[@]}" 2>&1 | tee -a "$log"
check_log ctest
echo "== sanitize: ctest ($n tests) done after $(( $(date +%s) - start )) s"

# (b) pytest against the sanitized extension.
pkg=$build/pkg
rm -rf "$pkg" && mkdir -p "$pkg"
(cd python && tar cf - --exclude="*.so" --exclude=__pycache__ myoscale) | (cd "$pkg" && tar xf -)
so=$(find "$build" -maxdepth 1 -name "_core*.so" | head -n 1)
[ -n "$so" ] || { echo "sanitize: no _core*.so in $build" >&2; exit 1; }
cp "$so" "$pkg/myoscale/"
run_py() { PYTHONPATH="$root/$pkg" LD_PRELOAD="$libasan $libstdcxx" "$py" "$@"; }
core=$(run_py -c "import myoscale._core as c; print(c.__file__)")
case "$core" in
  "$root/$pkg/"*) echo "sanitize: python imports $core" ;;
  *) echo "sanitize: python imported $core, not the sanitized build" >&2; exit 1 ;;
esac
present=()
for pat in "${py_patterns[@]}"; do
  found=(tests/python/"$pat".py tests/python/"$pat"_*.py)
  n_found=0
  for t in "${found[@]}"; do
    if [ -f "$t" ]; then present+=("$t"); n_found=$((n_found + 1)); fi
  done
  [ "$n_found" -gt 0 ] || echo "sanitize: no tests/python/$pat.py or ${pat}_*.py yet, skipped"
done
if [ ${#present[@]} -eq 0 ]; then
  echo "sanitize: none of the bad-input, reliability, concurrency modules exists; the Python part was skipped"
else
  echo "sanitize: pytest ${present[*]}"
  # --capture=sys: pytest's default fd capture would swallow the report of a process the
  # sanitizer ends. -p no:cacheprovider: nothing written into the tree. Exit status 5 (no
  # tests) fails too.
  run_py -m pytest -q -p no:cacheprovider --capture=sys "${present[@]}" 2>&1 | tee -a "$log"
  check_log pytest
fi
echo "== sanitize: done after $(( $(date +%s) - start )) s"
