# The two commands of the README: `make demo` (main job on built-in data) and `make test` (every test).
# Both install what they need first (scripts/install-deps.sh is idempotent).
PYTHON ?= python3
JOBS ?= $(shell nproc)
export CMAKE_BUILD_PARALLEL_LEVEL ?= $(JOBS)
CPP_BUILD := build/cpp
export PIP_BREAK_SYSTEM_PACKAGES := 1
DEMO_OUT ?= out/demo

.PHONY: deps install demo test test-cpp test-cpp-portable test-python dev bench clean

deps:
	bash scripts/install-deps.sh

# Non-isolated pip build: the build deps come from install-deps, and build/{wheel_tag} stays cached.
install: deps
	$(PYTHON) -m pip install --no-build-isolation -q .

demo: install
	holoscene demo --out $(DEMO_OUT)

# C++ library as an embedded consumer builds it (shared), with the gtest suite.
test-cpp: deps
	cmake -S . -B $(CPP_BUILD) -G Ninja -DHOLOSCENE_BUILD_TESTS=ON
	cmake --build $(CPP_BUILD)
	ctest --test-dir $(CPP_BUILD) --output-on-failure

# The same tests on the portable kernels (no x86 intrinsics), the build a non-x86 embedded target gets.
test-cpp-portable: deps
	cmake -S . -B build/cpp-portable -G Ninja -DHOLOSCENE_BUILD_TESTS=ON -DHOLOSCENE_PORTABLE=ON
	cmake --build build/cpp-portable
	ctest --test-dir build/cpp-portable --output-on-failure

test-python: install
	HOLOSCENE_CPP_BUILD_DIR=$(abspath $(CPP_BUILD)) $(PYTHON) -m pytest tests/python -q

test: test-cpp test-cpp-portable test-python

# Development: build the extension straight into python/holoscene, then `PYTHONPATH=python pytest`.
dev: deps
	cmake -S . -B build/dev -G Ninja -DHOLOSCENE_BUILD_PYTHON=ON -DHOLOSCENE_INPLACE=ON \
	  -DBUILD_SHARED_LIBS=OFF -DHOLOSCENE_BUILD_TESTS=ON
	cmake --build build/dev

bench: install
	$(PYTHON) benchmarks/run_all.py

clean:
	rm -rf build out python/holoscene/_core*.so

# ---- hardening (docs/robustness.md): coverage-guided fuzzing, sanitizers, soak ----
FUZZ_SECONDS ?= 60
.PHONY: fuzz test-sanitize soak

fuzz: dev
	$(PYTHON) fuzz/run.py --seconds $(FUZZ_SECONDS)

# ASan + UBSan build (build/asan) of the core, the extension and the gtests; gtest + pytest run under it.
test-sanitize: deps
	bash scripts/test-sanitize.sh

soak: dev
	$(PYTHON) benchmarks/soak.py
