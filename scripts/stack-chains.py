#!/usr/bin/env python3
"""The deepest call chains of a Cortex-M firmware ELF, by static analysis of its disassembly.

    scripts/stack-chains.py ELF [--from REGEX] [--through REGEX] [--top N]

For every function it adds up the stack its `push`, `vpush` and `sub sp, #n` reserve (in
Thumb code these are its prologue's) and reads the functions it calls (`bl`, and `b`/`b.w` to
another function: a tail call), then prints, for each function whose name matches `--from`
(default `main`), the chain of calls that needs the most stack, with each frame and the running
total; with `--through`, the deepest chain that passes through a function matching it (the
linearisation's, say, when the solver's is the deepest). The painted peak of
`reports/firmware.md` says how much stack a run used; this says which chain sets it, so that
one knows what to shrink.

Needs `arm-none-eabi-objdump` (Debian: binutils-arm-none-eabi). Not a proof of a bound: calls
through function pointers (`blx rN`) and `alloca`-style stack adjustments are not seen, and a
recursive call is cut where it recurses.
"""
import argparse
import re
import subprocess
import sys

FUNCTION = re.compile(r"^([0-9a-f]+) <(.*)>:$")
PUSH = re.compile(r"\bpush(?:\.w)?\s+\{([^}]*)\}")
VPUSH = re.compile(r"\bvpush\s+\{([^}]*)\}")
SUB_SP = re.compile(r"\bsub(?:\.w|w)?\s+sp, (?:sp, )?#(\d+)")
CALL = re.compile(r"\bbl\s+[0-9a-f]+ <([^>+]*)>")
BRANCH = re.compile(r"\bb(?:\.w)?\s+[0-9a-f]+ <([^>+]*)>")


def register_count(text):
    """Registers in a `{r4-r7, lr}` or `{d8-d15}` list."""
    count = 0
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            first, last = part.split("-")
            count += int(last[1:]) - int(first[1:]) + 1
        elif part:
            count += 1
    return count


ESCAPES = {"$LT$": "<", "$GT$": ">", "$C$": ",", "$u20$": " ", "$u27$": "'", "$u5b$": "[",
           "$u5d$": "]", "$u7b$": "{", "$u7d$": "}", "$RF$": "&", "$BP$": "*", "$SP$": "@",
           "$u3b$": ";", "$u7e$": "~", "..": "::"}


def demangle(name):
    """A legacy-mangled Rust symbol (`_ZN…17h<hash>E`) as a path; others as they are."""
    if not (name.startswith("_ZN") and name.endswith("E")):
        return name
    parts, i, body = [], 0, name[3:-1]
    while i < len(body) and body[i].isdigit():
        j = i
        while body[j].isdigit():
            j += 1
        length = int(body[i:j])
        parts.append(body[j:j + length])
        i = j + length
    if parts and re.fullmatch(r"h[0-9a-f]{16}", parts[-1]):
        parts.pop()
    text = "::".join(p[1:] if p.startswith("_$") else p for p in parts)
    for escape, char in ESCAPES.items():
        text = text.replace(escape, char)
    return text


def read_functions(elf):
    disassembly = subprocess.run(
        ["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", elf],
        capture_output=True, text=True, check=True).stdout
    functions, current = {}, None
    for line in disassembly.splitlines():
        m = FUNCTION.match(line)
        if m:
            current = m.group(2)
            functions[current] = {"frame": 0, "calls": set()}
            continue
        if current is None:
            continue
        f = functions[current]
        if m := PUSH.search(line):
            f["frame"] += 4 * register_count(m.group(1))
        elif m := VPUSH.search(line):
            regs = m.group(1)
            f["frame"] += (8 if regs.strip().startswith("d") else 4) * register_count(regs)
        elif m := SUB_SP.search(line):
            f["frame"] += int(m.group(1))
        if m := CALL.search(line):
            f["calls"].add(m.group(1))
        elif (m := BRANCH.search(line)) and m.group(1) != current:
            f["calls"].add(m.group(1))
    return functions


def deepest(functions):
    memo = {}

    def walk(name, path):
        if name in memo:
            return memo[name]
        if name in path or name not in functions:
            return 0, []
        path = path | {name}
        depth, chain = 0, []
        for callee in sorted(functions[name]["calls"]):
            d, c = walk(callee, path)
            if d > depth:
                depth, chain = d, c
        result = (functions[name]["frame"] + depth, [name] + chain)
        memo[name] = result
        return result

    return walk


def deepest_through(functions, walk, through):
    """The deepest chain from a function that reaches one matching `through` (None if none)."""
    memo = {}

    def go(name, path):
        if name in memo:
            return memo[name]
        if name in path or name not in functions:
            return None
        if re.search(through, demangle(name)):
            result = walk(name, frozenset())
        else:
            path = path | {name}
            best = None
            for callee in sorted(functions[name]["calls"]):
                c = go(callee, path)
                if c is not None and (best is None or c[0] > best[0]):
                    best = c
            result = None if best is None else (functions[name]["frame"] + best[0], [name] + best[1])
        memo[name] = result
        return result

    return go


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("elf")
    parser.add_argument("--from", dest="root", default=r"^main$",
                        help="regex of the functions to start from (default: main)")
    parser.add_argument("--through", help="regex: only chains through a matching function")
    parser.add_argument("--top", type=int, default=3, help="chains to print (default 3)")
    args = parser.parse_args()
    functions = read_functions(args.elf)
    walk = deepest(functions)
    roots = [n for n in functions if re.search(args.root, demangle(n))]
    if not roots:
        sys.exit(f"stack-chains: no function matches {args.root!r}")
    if args.through:
        go = deepest_through(functions, walk, args.through)
        found = [c for c in (go(n, frozenset()) for n in roots) if c is not None]
    else:
        found = [walk(n, frozenset()) for n in roots]
    chains = sorted(found, key=lambda c: -c[0])
    for depth, chain in chains[:args.top]:
        print(f"{depth:,} bytes from {demangle(chain[0])}")
        total = 0
        for name in chain:
            frame = functions.get(name, {"frame": 0})["frame"]
            total += frame
            print(f"  {frame:7,} {total:7,}  {demangle(name)[:120]}")


if __name__ == "__main__":
    main()
