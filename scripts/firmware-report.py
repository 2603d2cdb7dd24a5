#!/usr/bin/env python3
"""Turns the firmware's QEMU log and its ELF section sizes into reports/firmware.{json,md}.

Called by scripts/firmware-report.sh; standard library only. Exit code 1 when the run failed:
missing/failing result line, inconsistent instruction-counter calibration, or any step whose
status is not a success.
"""
import argparse
import json
import re
import statistics
import struct
import sys
from pathlib import Path

KIB = 1024
# A small Cortex-M4F part (192 KiB of flash, 64 KiB of RAM) and a re-plan, the first one
# included, inside 1.5 M instructions (12 ms at 125 MHz: its window of N_e = 3 periods of
# 10 ms with room for the control task). The preparation before the first sample is not a
# re-plan: it runs before the loop starts.
BUDGETS = {
    "flash_bytes": 192 * KIB,
    "ram_plus_stack_bytes": 64 * KIB,
    "mpc_step_instructions": 1_500_000,
}
FLASH_SECTIONS = (".vector_table", ".text", ".rodata", ".data")
RAM_SECTIONS = (".data", ".bss", ".uninit")
# Workload names printed by the firmware -> JSON keys the issue asks for.
HEADLINE_KEYS = {
    "mpc": "mpc_step_instructions",
    "solver": "solver_instructions",
    "wbc": "wbc_step_instructions",
}


def elf_sections(path):
    """Section name -> size of the allocated sections of a 32-bit little-endian ELF."""
    data = Path(path).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 1 or data[5] != 1:
        raise SystemExit(f"{path}: not a 32-bit little-endian ELF")
    shoff, = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x2E)
    headers = [struct.unpack_from("<IIIIIIIIII", data, shoff + i * shentsize) for i in range(shnum)]
    strtab = headers[shstrndx]
    names = data[strtab[4]:strtab[4] + strtab[5]]
    sizes = {}
    for name_off, _type, flags, _addr, _off, size, *_ in headers:
        name = names[name_off:names.index(b"\0", name_off)].decode()
        if flags & 0x2 and size:  # SHF_ALLOC
            sizes[name] = size
    return sizes


def parse_fields(line):
    return dict(re.findall(r"(\w+)=(\S+)", line))


def parse_log(text):
    run = {"steps": {}, "summaries": {}, "outputs": {}, "calibration": None,
           "stack": None, "mpc_setup": None, "result": None, "other": []}
    for line in text.splitlines():
        if not line.startswith("HMPC "):
            if line.strip():
                run["other"].append(line)
            continue
        kind = line.split()[1].split("=")[0]
        fields = parse_fields(line)
        if kind == "step":
            run["steps"].setdefault(fields["workload"], []).append(fields)
        elif kind == "summary":
            run["summaries"][fields["workload"]] = fields
        elif kind == "output":
            run["outputs"].setdefault(fields["workload"], {}).setdefault(
                int(fields["k"]), {})[int(fields["j"])] = float(fields["value"])
        elif kind == "calibration":
            run["calibration"] = fields
        elif kind == "stack":
            run["stack"] = fields
        elif kind == "mpc_setup":
            run["mpc_setup"] = fields
        elif kind.startswith("result"):
            run["result"] = fields.get("result")
    return run


def step_ok(step):
    return step.get("ok", "1") == "1"


PER_STEP_REL_DIFF = {}


def torque_rel_diff(firmware_outputs, reference_path, steps=None):
    """Max over steps (all, or those in `steps`) of ||tau_fw - tau_host||_inf / max(||tau_host||_inf, floor)."""
    if reference_path is None or not Path(reference_path).exists():
        return None, "no host reference file"
    reference = json.loads(Path(reference_path).read_text())
    floor = float(reference.get("torque_floor", 1e-3))
    worst = 0.0
    compared = 0
    for k, host in enumerate(reference["torques"]):
        fw = firmware_outputs.get(k)
        if fw is None or (steps is not None and k not in steps):
            continue
        fw_vec = [fw.get(j, float("nan")) for j in range(len(host))]
        diff = max(abs(a - b) for a, b in zip(fw_vec, host))
        scale = max(floor, max(abs(b) for b in host))
        PER_STEP_REL_DIFF[k] = diff / scale
        worst = max(worst, diff / scale)
        compared += 1
    if compared == 0:
        return None, "firmware printed no torques for the reference steps"
    return worst, f"{compared} steps compared"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--log", required=True)
    ap.add_argument("--qemu-rc", type=int, required=True)
    ap.add_argument("--elf-board", help="board build (defmt); without it sizes are the QEMU build's")
    ap.add_argument("--elf-qemu", required=True)
    ap.add_argument("--reference", default=None)
    ap.add_argument("--json", required=True)
    ap.add_argument("--md", required=True)
    ap.add_argument("--meta", action="append", default=[], help="key=value for the report header")
    args = ap.parse_args()

    meta = dict(item.split("=", 1) for item in args.meta)
    board = elf_sections(args.elf_board or args.elf_qemu)
    meta.setdefault("sizes_from", "board" if args.elf_board else "qemu")
    qemu_sections = elf_sections(args.elf_qemu)
    log_text = Path(args.log).read_text(errors="replace")
    run = parse_log(log_text)

    problems = []
    if args.qemu_rc != 0:
        problems.append(f"QEMU exited with code {args.qemu_rc}"
                        + (" (timed out)" if args.qemu_rc == 124 else ""))
    if run["result"] != "pass":
        problems.append(f"firmware result line: {run['result']!r}")
    cal = run["calibration"]
    if cal is None or cal.get("consistent") != "1":
        problems.append("instruction counter calibration missing or inconsistent "
                        "(QEMU must run with -icount shift=0)")
    for name, steps in run["steps"].items():
        for step in steps:
            if not step_ok(step):
                problems.append(f"{name} step {step['k']}: status {step['status']}")

    def summary(name, only=None):
        """Median and max count over the steps of `name` (those passing `only`, if given)."""
        steps = [s for s in run["steps"].get(name, []) if only is None or only(s)]
        if not steps:
            return None
        counts = [int(s["count"]) for s in steps]
        stack = run["summaries"].get(name, {}).get("stack_bytes")
        return {"median": int(statistics.median(counts)), "max": max(counts), "steps": len(counts),
                "stack_bytes": None if stack is None else int(stack)}

    def replanned(step):
        return step["status"] not in ("planned", "fallback")

    flash = sum(board.get(s, 0) for s in FLASH_SECTIONS)
    static_ram = sum(board.get(s, 0) for s in RAM_SECTIONS)
    peak_stack = int(run["stack"]["peak_bytes"]) if run["stack"] else None
    # The host reference is the paper controller's closed-loop run: it applies only where the
    # firmware replayed that run's states.
    replayed_host_run = (run["mpc_setup"] or {}).get("states") in (None, "host_run")
    if not replayed_host_run:
        args.reference = None
    rel_diff, rel_note = torque_rel_diff(run["outputs"].get("mpc", {}), args.reference)
    if not replayed_host_run:
        rel_note = ("not compared: the firmware replayed the nominal's states, not the host's "
                    "recorded run of the paper's controller")
    # Steps whose torque came from a solved plan (not the WBC fallback).
    planned_ok = {int(s["k"]) for s in run["steps"].get("mpc", []) if step_ok(s)}
    rel_diff_ok, _ = torque_rel_diff(run["outputs"].get("mpc", {}), args.reference, planned_ok)

    report = {
        "flash_bytes": flash,
        "static_ram_bytes": static_ram,
        "peak_stack_bytes": peak_stack,
        # A re-planning step linearises, condenses and solves; the N_e - 1 steps between only
        # read the plan (or run the WBC fallback), so the MPC figure is over re-planning steps.
        "mpc_step_instructions": summary("mpc", replanned),
        "mpc_all_steps_instructions": summary("mpc"),
        "solver_instructions": summary("solver"),
        "wbc_step_instructions": summary("wbc"),
        "max_torque_rel_diff_vs_host": rel_diff,
        "max_torque_rel_diff_vs_host_planned_steps": rel_diff_ok,
        "workloads": {name: summary(name) for name in run["steps"]},
        "mpc_setup": run["mpc_setup"],
        "sections_board_build": board,
        "sections_qemu_build": qemu_sections,
        "qemu_flash_bytes": sum(qemu_sections.get(s, 0) for s in FLASH_SECTIONS),
        "qemu_static_ram_bytes": sum(qemu_sections.get(s, 0) for s in RAM_SECTIONS),
        "calibration": cal,
        "budgets": BUDGETS,
        "passed": not problems,
        "problems": problems,
        "meta": meta,
    }
    Path(args.json).write_text(json.dumps(report, indent=2, sort_keys=False) + "\n")
    Path(args.md).write_text(render_md(report, run, rel_note))
    for p in problems:
        print(f"firmware-report: FAIL: {p}", file=sys.stderr)
    return 1 if problems else 0


def fmt_count(value):
    return "null" if value is None else f"{value:,}"


def render_md(r, run, rel_note):
    meta = r["meta"]
    lines = [
        "# Firmware report",
        "",
        "Generated by `scripts/firmware-report.sh`; do not edit by hand.",
        f"Target: `thumbv7em-none-eabihf`, {meta.get('board', 'Cortex-M4F, QEMU mps2-an386')}, scalar `{meta.get('real', 'f32')}`,"
        f" {meta.get('qemu', 'qemu-system-arm')}, {meta.get('rustc', 'rustc')}, commit `{meta.get('commit', '?')}`.",
        "",
        "Counts are **instructions executed** (QEMU `-icount shift=0`: 1 ns of virtual time per",
        "instruction, read through SysTick at the board's 25 MHz clock, so the resolution is one tick",
        "= 40 instructions), not cycles: a Cortex-M4F needs more cycles than instructions",
        "(loads, branches, FPU divides and square roots take several).",
        "",
        "## Summary",
        "",
        "| quantity | value | goal | met |",
        "| --- | --- | --- | --- |",
    ]

    def goal_row(label, value, goal, unit=""):
        met = "n/a" if value is None else ("yes" if value <= goal else "**no**")
        lines.append(f"| {label} | {fmt_count(value)}{unit} | ≤ {goal:,}{unit} | {met} |")

    ram_stack = None if r["peak_stack_bytes"] is None else r["static_ram_bytes"] + r["peak_stack_bytes"]
    goal_row("flash (`.vector_table`+`.text`+`.rodata`+`.data`), bytes", r["flash_bytes"], BUDGETS["flash_bytes"])
    lines.append(f"| static RAM (`.data`+`.bss`+`.uninit`), bytes | {fmt_count(r['static_ram_bytes'])} | | |")
    lines.append(f"| peak stack (painted), bytes | {fmt_count(r['peak_stack_bytes'])} | | |")
    goal_row("static RAM + peak stack, bytes", ram_stack, BUDGETS["ram_plus_stack_bytes"])
    mpc = r["mpc_step_instructions"]
    goal_row("MPC re-plan incl. the first, instructions (max)", None if mpc is None else mpc["max"],
             BUDGETS["mpc_step_instructions"])
    prep = r["workloads"].get("mpc_prepare")
    if prep is not None:
        lines.append(f"| preparation before the first sample (`Mpc::prepare`), instructions | {fmt_count(prep['max'])} | | |")
    lines.append("")
    if meta.get("sizes_from") == "qemu":
        lines.append("Sizes are of the QEMU build (text over semihosting, includes `core::fmt`; the board build"
                     " with defmt is some 20 KB smaller). Peak stack is measured on the QEMU build.")
    else:
        lines.append("Sizes are of the board build (defmt over RTT); the QEMU build, which formats text for")
        lines.append(f"semihosting, has {r['qemu_flash_bytes']:,} bytes of flash and {r['qemu_static_ram_bytes']:,} of static RAM."
                     " Peak stack is measured on the QEMU build (it includes `core::fmt`).")
    if meta.get("note"):
        lines += ["", meta["note"]]
    lines += ["", "## Instructions per step", "",
              "| workload | what is timed | steps | median | max | stack, bytes |",
              "| --- | --- | --- | --- | --- | --- |"]
    what = {
        "counter_check": "loops of known length (self-test of the timing path)",
        "model": "all ScorpioReduced terms at one state (M, b, J_c, J̇_c q̇, 2 frames)",
        "wbc": "hierarchical WBC step incl. constrained dynamics",
        "mpc": "MPC step, every step (re-planning and plan-reading)",
        "solver": "QCQP solve inside each re-planning MPC step",
        "mpc_prepare": "preparation before the first sample: the first horizon's stages linearised,"
                       " its matrices condensed (nominal only)",
    }
    for name, s in r["workloads"].items():
        stack = "" if s.get("stack_bytes") is None else f"{s['stack_bytes']:,}"
        lines.append(f"| {name} | {what.get(name, '')} | {s['steps']} | {fmt_count(s['median'])} |"
                     f" {fmt_count(s['max'])} | {stack} |")
    if mpc is not None:
        lines.append(f"| mpc (re-planning steps) | linearise + condense + solve | {mpc['steps']} |"
                     f" {fmt_count(mpc['median'])} | {fmt_count(mpc['max'])} | |")
    setup = r.get("mpc_setup") or {}
    if setup.get("enabled") == "1":
        lines += ["", f"Scenario: `{setup.get('scenario', 'paper')}` (hierarchy `{setup.get('hierarchy', 'elastic')}`)."
                  f" MPC states: `{setup.get('states')}` (`host_run` = the host's closed-loop run shipped as"
                  " data, `nominal` = the nominal trajectory's states; the nominal table itself is the"
                  " host's f64 one, shipped in flash by build.rs). Stack of the set-up, not timed:"
                  f" building the controller {setup.get('init_stack_bytes')} bytes."]
    elif setup.get("enabled") == "0":
        lines += ["", "The MPC workload is not built in (cargo feature `mpc` off)."]
    missing = [name for name in HEADLINE_KEYS if r[HEADLINE_KEYS[name]] is None]
    if missing:
        lines += ["", "Not measured (the workload is not in this build; the JSON has `null`): "
                  + ", ".join(f"`{HEADLINE_KEYS[n]}`" for n in missing) + "."]
    lines += ["", f"## {meta.get('real', 'f32')} firmware vs f64 host", ""]
    if r["max_torque_rel_diff_vs_host"] is None:
        lines.append(f"`max_torque_rel_diff_vs_host`: null ({rel_note}).")
    else:
        lines.append(f"`max_torque_rel_diff_vs_host` = {r['max_torque_rel_diff_vs_host']:.3e} ({rel_note}):"
                     " max over steps of ‖τ_fw − τ_host‖∞ / max(‖τ_host‖∞, floor).")
        if r.get("max_torque_rel_diff_vs_host_planned_steps") is not None:
            lines.append("Over the steps whose torque came from a solved plan (no WBC fallback): "
                         f"{r['max_torque_rel_diff_vs_host_planned_steps']:.3e}.")
        # Where the two runs part (first step off by more than 1e-3), and how close they were before.
        apart = sorted(k for k, d in PER_STEP_REL_DIFF.items() if d > 1e-3)
        if apart:
            before = [d for k, d in PER_STEP_REL_DIFF.items() if k < apart[0]]
            close = f" (≤ {max(before):.1e} over steps 0–{apart[0] - 1})" if before else ""
            lines.append(f"The difference first exceeds 1e-3 at step {apart[0]}{close}.")
    lines += ["", "## Steps", "",
              "| workload | k | status | iterations | instructions | torque rel. diff vs host |",
              "| --- | --- | --- | --- | --- | --- |"]
    for name, steps in run["steps"].items():
        for s in steps:
            diff = PER_STEP_REL_DIFF.get(int(s["k"])) if name == "mpc" else None
            diff_text = "" if diff is None else f"{diff:.1e}"
            lines.append(f"| {name} | {s['k']} | {s['status']} | {s['iterations']} | {int(s['count']):,} | {diff_text} |")
    lines += ["", "## Result", ""]
    lines.append("**pass**" if r["passed"] else "**FAIL**: " + "; ".join(r["problems"]))
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
