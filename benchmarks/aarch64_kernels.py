#!/usr/bin/env python3
"""NEON against portable scalar kernels of the aarch64 build, under qemu-aarch64 (`make bench-aarch64`).

    python3 benchmarks/aarch64_kernels.py --build build/aarch64-bench [--rounds 5] [--out FILE.md]

Runs bench_kernels_neon and bench_kernels_scalar (benchmarks/cpp: the same kernel sources, compiled with NEON
intrinsics + GCC's vectoriser, and with -DHOLOSCENE_NO_NEON -fno-tree-vectorize) alternately, `rounds` times
each, and reports per kernel the median emulated time of both and their ratio. Emulated timings are not
hardware timings: qemu translates each guest instruction, so the ratio mostly follows the number of guest
instructions, and NEON ops that qemu lowers to host SIMD weigh less than on silicon. The instructions per
kernel call are counted exactly: qemu-user-static 7.2 has no plugin support (no insn plugin), so the count
is the number of executed one-instruction blocks logged by `-singlestep -d exec,nochain` inside the
benchmark's own .text (`-dfilter`; libc's memcpy/memset and libgomp are not counted) in a run with one
call minus a run with the setup only, on 4x smaller inputs (--small 1: the logging costs ~1 us per
instruction). Also summarises GCC's vectorisation report (vectorize-*.txt).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

PREFIX = os.environ.get("HOLOSCENE_AARCH64_PREFIX", "/opt/holoscene-aarch64")


def qemu() -> list[str]:
    exe = shutil.which("qemu-aarch64-static") or shutil.which("qemu-aarch64")
    if exe is None:
        raise SystemExit("qemu-aarch64-static not found: run scripts/install-deps-aarch64.sh")
    return [exe, "-E", f"LD_LIBRARY_PATH={PREFIX}/usr/lib/aarch64-linux-gnu"]


def run_bench(exe: Path, *args: str) -> dict[str, float]:
    out = subprocess.run([*qemu(), str(exe), *args], check=True, capture_output=True, text=True).stdout
    res = {}
    for line in out.splitlines():
        name, ns, _ = line.split()
        res[name] = float(ns)
    return res


def text_range(exe: Path) -> str:
    """The executable's .text as a qemu -dfilter range (the kernels are compiled into it, not in a library)."""
    readelf = shutil.which("aarch64-linux-gnu-readelf") or "readelf"
    out = subprocess.run([readelf, "-SW", str(exe)], check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        f = line.replace("[ ", "[").split()
        if len(f) > 5 and f[1] == ".text":
            return f"0x{f[3]}+0x{f[5]}"
    raise SystemExit(f"no .text section in {exe}")


def count_insns(exe: Path, kernel: str, reps: int) -> int:
    """Guest instructions executed inside the executable's .text (libc's memcpy/memset are not counted)."""
    cmd = [*qemu(), "-singlestep", "-d", "exec,nochain", "-dfilter", text_range(exe), str(exe),
           "--only", kernel, "--reps", str(reps), "--small", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    n = 0
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.startswith(b"Trace"):
            n += 1
    if proc.wait() != 0:
        raise SystemExit(f"{' '.join(cmd)} failed")
    return n


def vector_report(build: Path) -> dict[str, list[int]]:
    """Per kernel file: the source lines of its own loops that GCC reports as vectorized."""
    res = {}
    for f in sorted(build.glob("vectorize-*.txt")):
        name = f.stem.removeprefix("vectorize-") + ".cpp"
        lines = {int(m.group(1)) for m in re.finditer(rf"/{re.escape(name)}:(\d+):\d+: optimized: loop vectorized",
                                                       f.read_text())}
        res[name] = sorted(lines)
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", type=Path, default=Path("build/aarch64-bench"))
    ap.add_argument("--rounds", type=int, default=5, help="alternating runs of each binary (>= 1)")
    ap.add_argument("--reps", type=int, default=3, help="calls per kernel per run (median taken)")
    ap.add_argument("--no-insns", action="store_true", help="skip the instruction counts (slow)")
    ap.add_argument("--out", type=Path, help="also write the markdown table here")
    a = ap.parse_args()
    if a.rounds < 1 or a.reps < 1:
        raise SystemExit(f"--rounds and --reps must be >= 1, got {a.rounds} and {a.reps}")
    exes = {v: a.build / f"bench_kernels_{v}" for v in ("neon", "scalar")}
    for v, e in exes.items():
        if not e.exists():
            raise SystemExit(f"--build: {e} does not exist (cmake -S benchmarks/cpp -B {a.build} with the toolchain)")
    times: dict[str, dict[str, list[float]]] = {"neon": {}, "scalar": {}}
    for _ in range(a.rounds):
        for v in ("neon", "scalar"):
            for k, ns in run_bench(exes[v], "--reps", str(a.reps)).items():
                times[v].setdefault(k, []).append(ns)
    kernels = list(times["neon"])
    small = list(run_bench(exes["neon"], "--reps", "0", "--small", "1"))  # the same kernels on 4x smaller inputs
    insns: dict[str, dict[str, int]] = {"neon": {}, "scalar": {}}
    if not a.no_insns:
        for v in ("neon", "scalar"):
            setup = count_insns(exes[v], "none", 0)  # the setup is the same whichever kernel runs
            for k, ks in zip(kernels, small):
                insns[v][k] = count_insns(exes[v], ks, 1) - setup
    lines = ["| kernel (one call, 1 thread) | NEON, emulated ms | scalar, emulated ms | scalar / NEON time |"
             " input for the counts | NEON insns / call | scalar insns / call | scalar / NEON insns |",
             "|---|---|---|---|---|---|---|---|"]
    for k, ks in zip(kernels, small):
        tn, ts = statistics.median(times["neon"][k]) / 1e6, statistics.median(times["scalar"][k]) / 1e6
        row = f"| {k} | {tn:.2f} | {ts:.2f} | {ts / tn:.2f} |"
        if insns["neon"]:
            n_i, s_i = insns["neon"][k], insns["scalar"][k]
            row += f" {ks} | {n_i:,} | {s_i:,} | {s_i / n_i:.2f} |"
        else:
            row += " - | - | - | - |"
        lines.append(row)
    rep = vector_report(a.build)
    if rep:
        lines.append("")
        lines.append("GCC's vectorisation report of the NEON build (`-fopt-info-vec-optimized`), the kernel files' own "
                     "loops vectorized (source lines): " +
                     "; ".join(f"{k}: {', '.join(map(str, v)) or 'none'}" for k, v in rep.items()))
    text = "\n".join(lines)
    print(text)
    if a.out:
        a.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
