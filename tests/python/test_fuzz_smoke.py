"""Smoke run of every fuzz harness (fuzz/fuzz_*.py): its seeds plus deterministic mutations of them, a
second or so each. The long coverage-guided runs are ``make fuzz`` (results in docs/robustness.md); this
keeps the harnesses working and replays the inputs that once crashed (fuzz/regressions/<harness>/)."""
import importlib
import os
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

import holoscene

pytest.importorskip("atheris")  # the kernel harnesses decode their input with atheris.FuzzedDataProvider

FUZZ = Path(__file__).resolve().parents[2] / "fuzz"
HARNESSES = sorted(p.stem[len("fuzz_"):] for p in FUZZ.glob("fuzz_*.py"))
SECONDS = 1.2  # per harness
SHORT = {"context_model", "street_scenes", "priors", "indoor_scenes", "visual_genome", "query", "tracks",
         "context_infer", "cloud_boxes", "tracker", "octomap_insert"}  # the later harnesses: 0.3 s each keeps the suite's time


def _mutations(seeds: list[bytes], rng: np.random.Generator):
    while True:
        data = bytearray(seeds[rng.integers(len(seeds))] if seeds else b"")
        for _ in range(int(rng.integers(1, 6))):
            op = rng.integers(5)
            if op == 0 and data:  # flip a byte
                data[rng.integers(len(data))] = int(rng.integers(256))
            elif op == 1:  # insert bytes
                at = int(rng.integers(len(data) + 1))
                data[at:at] = rng.integers(0, 256, int(rng.integers(1, 9)), dtype=np.uint8).tobytes()
            elif op == 2 and data:  # truncate
                del data[int(rng.integers(len(data))):]
            elif op == 3 and data:  # duplicate a slice
                a = int(rng.integers(len(data)))
                data[a:a] = data[a:a + int(rng.integers(1, 32))]
            else:  # an interesting token
                tok = [b"nan", b"-1", b"0", b"1e308", b"\xff", b"\n", b"inf", b"99999999999"][rng.integers(8)]
                at = int(rng.integers(len(data) + 1))
                data[at:at] = tok
        yield bytes(data)


@pytest.mark.parametrize("name", HARNESSES)
def test_harness_survives_seeds_and_mutations(name, monkeypatch):
    # fuzz/_common.py sets HOLOSCENE_MEMORY_LIMIT for harness processes; monkeypatch undoes it after this
    # test, so later tests of this process see the default budget again
    monkeypatch.setenv("HOLOSCENE_MEMORY_LIMIT", os.environ.get("HOLOSCENE_MEMORY_LIMIT", ""))
    if not os.environ["HOLOSCENE_MEMORY_LIMIT"]:
        monkeypatch.delenv("HOLOSCENE_MEMORY_LIMIT")
    limit_before = holoscene.get_memory_limit()  # the core reads the variable once, at its first use
    try:
        _run_harness(name)
    finally:
        holoscene.set_memory_limit(limit_before)


def _run_harness(name):
    sys.path.insert(0, str(FUZZ))
    try:
        harness = importlib.import_module(f"fuzz_{name}")
    finally:
        sys.path.remove(str(FUZZ))
    seeds = [p.read_bytes() for p in sorted((FUZZ / "corpus" / name).glob("*"))]
    replays = [p.read_bytes() for p in sorted((FUZZ / "regressions" / name).glob("*"))]
    assert seeds, f"fuzz/corpus/{name} has no seeds"
    for data in seeds + replays + [b""]:
        harness.test_one_input(data)  # anything but ValueError/OSError (caught inside) fails the test
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    end, n = time.monotonic() + (0.3 if name in SHORT else SECONDS), 0
    for data in _mutations(seeds, rng):
        harness.test_one_input(data)
        n += 1
        if time.monotonic() > end and n >= 20:
            break
