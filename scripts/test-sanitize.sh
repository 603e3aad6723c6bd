#!/usr/bin/env bash
# `make test-sanitize`: the core, the extension and the gtest suite built with AddressSanitizer +
# UndefinedBehaviorSanitizer (build/asan), then the gtest suite and the pytest suite run under them (Python
# loads the instrumented extension with the ASan runtime preloaded). Any report fails the run.
# PYTEST_ARGS narrows the pytest part (default: tests/python but the consumer/example/wheel packaging tests);
# SKIP_PYTEST=1 runs the gtests only.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BUILD=${SANITIZE_BUILD:-build/asan}
PYTHON=${PYTHON:-python3}
SAN="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHOLOSCENE_BUILD_PYTHON=ON \
  -DHOLOSCENE_BUILD_TESTS=ON -DBUILD_SHARED_LIBS=OFF -DHOLOSCENE_INPLACE=OFF \
  -DCMAKE_CXX_FLAGS="$SAN" -DCMAKE_C_FLAGS="$SAN" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_MODULE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" > "$BUILD.configure.log"
cmake --build "$BUILD"

# LeakSanitizer stays on for the gtests (our code only); halt on the first UB report.
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:check_initialization_order=1"
export LSAN_OPTIONS="suppressions=$ROOT/scripts/sanitize.supp:print_suppressions=0"
ctest --test-dir "$BUILD" --output-on-failure -j "${JOBS:-2}"
[ "${SKIP_PYTEST:-0}" = 1 ] && exit 0

# A private copy of the package with the instrumented extension (python/holoscene keeps the dev build).
PKG="$BUILD/python"
rm -rf "$PKG" && mkdir -p "$PKG"
cp -r python/holoscene "$PKG/holoscene"
rm -f "$PKG"/holoscene/_core*.so
cp "$BUILD"/_core*.so "$PKG/holoscene/"
# The interpreter is not instrumented: preload the runtimes; Python's own allocations are not ours to
# leak-check (detect_leaks=0), and PYTHONMALLOC=malloc routes them through ASan's heap checks.
export LD_PRELOAD="$(g++ -print-file-name=libasan.so):$(g++ -print-file-name=libubsan.so)"
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:allow_user_segv_handler=1"
export PYTHONMALLOC=malloc
PYTHONPATH="$PKG" $PYTHON -c "import holoscene, os; assert os.path.dirname(holoscene.__file__).startswith('$ROOT/$PKG'), holoscene.__file__"
# test_consumer, test_example_cpp and test_packaging build uninstrumented C++ projects / a wheel: packaging, not memory.
# test_spark_dsg: the third-party spark_dsg extension aborts (no sanitizer report) under the preloaded ASan runtime
DEFAULT_ARGS="tests/python --ignore=tests/python/test_consumer.py --ignore=tests/python/test_example_cpp.py --ignore=tests/python/test_packaging.py --ignore=tests/python/test_spark_dsg.py"
# shellcheck disable=SC2086
PYTHONPATH="$PKG" $PYTHON -m pytest -q -p no:cacheprovider ${PYTEST_ARGS:-$DEFAULT_ARGS}
