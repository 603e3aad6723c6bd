# The two commands of the README: `make demo` (main job on built-in data) and `make test` (every test).
# Both install what they need first (scripts/install-deps.sh is idempotent).
PYTHON ?= python3
JOBS ?= $(shell nproc)
export CMAKE_BUILD_PARALLEL_LEVEL ?= $(JOBS)
CPP_BUILD := build/cpp
export PIP_BREAK_SYSTEM_PACKAGES := 1
DEMO_OUT ?= out/demo

.PHONY: deps install demo test test-cpp test-cpp-portable test-python dev bench clean test-cpp-aarch64 bench-aarch64 api-docs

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

# docs/api from the docstrings (tests/python/test_api_docs.py fails when it is out of date).
api-docs:
	PYTHONPATH=python $(PYTHON) scripts/gen-api-docs.py

bench: install
	$(PYTHON) benchmarks/run_all.py

clean:
	rm -rf build out python/holoscene/_core*.so

# The embedded target (docs/embedded.md): the core without PCL cross-built for aarch64, its gtest suite and
# the consumer project (against the installed arm64 core) run under qemu-aarch64-static. Separate from
# `make test`: it would add 8-13 minutes on this 2-core machine (docs/embedded.md: timings, last green run).
AARCH64_BUILD := build/aarch64
AARCH64_INSTALL := $(abspath build/aarch64-install)
AARCH64_CMAKE := -G Ninja -DCMAKE_TOOLCHAIN_FILE=$(abspath cmake/toolchains/aarch64-linux-gnu.cmake)
test-cpp-aarch64:
	bash scripts/install-deps-aarch64.sh
	cmake -S . -B $(AARCH64_BUILD) $(AARCH64_CMAKE) -DHOLOSCENE_WITH_PCL=OFF -DHOLOSCENE_BUILD_TESTS=ON \
	  -DCMAKE_INSTALL_PREFIX=$(AARCH64_INSTALL)
	cmake --build $(AARCH64_BUILD)
	ctest --test-dir $(AARCH64_BUILD) --output-on-failure -j $(JOBS)
	cmake --install $(AARCH64_BUILD)
	cmake -S tests/consumer -B build/aarch64-consumer $(AARCH64_CMAKE) -DCMAKE_PREFIX_PATH=$(AARCH64_INSTALL)
	cmake --build build/aarch64-consumer
	ctest --test-dir build/aarch64-consumer --output-on-failure

# NEON against the portable scalar kernels under qemu (emulated timings, not hardware ones): BENCHMARKS.md.
bench-aarch64: test-cpp-aarch64
	cmake -S benchmarks/cpp -B build/aarch64-bench $(AARCH64_CMAKE)
	cmake --build build/aarch64-bench
	$(PYTHON) benchmarks/aarch64_kernels.py --build build/aarch64-bench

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
