#!/usr/bin/env python3
"""Where a QCQP solve spends its instructions: hmpc's solver under callgrind (valgrind).

A profile, not a benchmark or a test (CI does not run it). Instruction counts are exact and do
not depend on what else the machine runs, so they can be taken while it is busy; they are not
times (a vectorised kernel does more work per instruction). See docs/performance.md.

    scripts/qcqp-profile.py [--hmpc BIN] [--method auto|interior-point|active-set]
                            [--precision f64|f32] [--polish on|off] [--repeat N] [--top K]
                            FILE.json...

Counts only what runs inside `hmpc_core::qcqp::ipm::solve` (not the JSON reading), divided by
the `--repeat` solves of each file. Prints each file's instructions per solve with its method,
iterations and Newton steps, then the functions' own instructions summed over the files (the
kernels the compiler inlined count in the function they were inlined into).
"""
import argparse
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

SOLVE = "hmpc_core::qcqp::ipm::solve*"


def self_costs(annotated):
    """Own instructions per function name from `callgrind_annotate` output."""
    costs = collections.Counter()
    line = re.compile(r"\s*([0-9,]+) \([ 0-9.]+%\)\s+(?:\S*?\.(?:rs|c|S|h)|\?\?\?):(.+)")
    for text in annotated.splitlines():
        m = line.match(text)
        if not m or "PROGRAM TOTALS" in text:
            continue
        name = re.sub(r" \[.*\]$", "", m.group(2)).strip()
        costs[name] += int(m.group(1).replace(",", ""))
    return costs


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hmpc", default="target/release/hmpc")
    ap.add_argument("--method", default="interior-point")
    ap.add_argument("--precision", default="f64")
    ap.add_argument("--polish", default="off")
    ap.add_argument("--repeat", type=int, default=4)
    ap.add_argument("--top", type=int, default=20)
    ap.add_argument("files", nargs="+")
    args = ap.parse_args()
    for tool in ("valgrind", "callgrind_annotate"):
        if shutil.which(tool) is None:
            sys.exit(f"qcqp-profile: {tool} not found (apt-get install valgrind)")
    if not os.access(args.hmpc, os.X_OK):
        sys.exit(f"qcqp-profile: no hmpc binary at {args.hmpc} (cargo build --release -p hmpc)")

    total = 0
    costs = collections.Counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "callgrind.out")
        for path in args.files:
            cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                   f"--toggle-collect={SOLVE}", args.hmpc, "qcqp", "solve", path,
                   "--method", args.method, "--precision", args.precision,
                   "--polish", args.polish, "--repeat", str(args.repeat), "--json"]
            run = subprocess.run(cmd, capture_output=True, text=True)
            if run.returncode not in (0, 1):
                sys.exit(f"qcqp-profile: {path}: hmpc exited {run.returncode}\n{run.stderr}")
            result = json.loads(run.stdout)
            annotated = subprocess.run(["callgrind_annotate", "--auto=no", out], capture_output=True,
                                       text=True, check=True).stdout
            m = re.search(r"([0-9,]+) \([ 0-9.]+%\)\s+PROGRAM TOTALS", annotated)
            ir = int(m.group(1).replace(",", "")) // args.repeat if m else 0
            total += ir
            for name, cost in self_costs(annotated).items():
                costs[name] += cost // args.repeat
            print(f"{path}: {ir:,} instructions per solve, {result['method']}, "
                  f"{result['iterations']} iterations, {result['newton_steps']} Newton steps, "
                  f"{result['status']}")
    print(f"\ntotal {total:,} instructions per solve over {len(args.files)} files")
    print(f"\n| own instructions | share | function |\n| ---: | ---: | --- |")
    for name, cost in costs.most_common(args.top):
        # Generic parameters (`<T>`, `<T, _>`) off; trait paths (`<A as B>::f`) kept.
        short = name
        while re.search(r"<[^<>:]*>", short):
            short = re.sub(r"<[^<>:]*>", "", short)
        print(f"| {cost:,} | {100 * cost / max(total, 1):.1f} % | `{short[:100]}` |")


if __name__ == "__main__":
    main()
