#!/usr/bin/env python3
"""Side-by-side solve times of hmpc and its peers on exported MPC QCQPs (a benchmark, not a test).

    scripts/peer-bench.sh            # sets up the virtual environment and runs this

For each `qcqp-*.json` of each directory given (the files `hmpc simulate --export-qcqp DIR`
writes), every solver solves the same problem cold, REPEATS times, best time kept (its own
timer where it has one), interleaved problem by problem:
  hmpc      `hmpc qcqp solve --method auto|interior-point [--polish off] --repeat R` (its solve
            time, µs); `--polish off` returns the interior point's own point, as the peers do
  QOCO      the quadratic constraints as second-order cones (tol 1e-8)
  Clarabel  the same cone form (Python package)
  DAQP      the QP part only (quadratic constraints dropped), against hmpc's active set on it
Prints the medians and the ratios to hmpc's interior point.

hmpc has no set-up: its solve time covers everything a new problem needs (the data checks,
every factorisation). QOCO and DAQP time their set-up apart from their solve, and both are
shown. DAQP's set-up factors the Hessian (`H = RᵀR`, then `A R⁻¹`), which an MPC's re-plan
cannot skip (its Hessian changes with every linearisation): `setup + solve` is its like-for-like
time against hmpc's active set. QOCO's set-up is the KKT system's ordering and symbolic
factorisation, which an MPC with a fixed sparsity pattern would do once: its solve alone is the
conservative comparison, the one the README's ratios use. Clarabel's Python interface reports its solve
only.
"""
import glob, json, os, subprocess, sys, tempfile
import numpy as np
import scipy.sparse as sp

REPEATS = int(os.environ.get("REPEATS", "20"))
HMPC = os.environ.get("HMPC", "target/release/hmpc")


def load(path):
    d = json.load(open(path))
    n = len(d["q"])
    arr = lambda k, shape: np.array(d[k], dtype=float).reshape(shape) if d.get(k) else np.zeros(shape)
    P = arr("P", (n, n))
    A = np.array(d.get("A") or np.zeros((0, n)), dtype=float).reshape(-1, n)
    G = np.array(d.get("G") or np.zeros((0, n)), dtype=float).reshape(-1, n)
    bound = lambda k, none: np.array([none if v is None else v for v in d.get(k, [None] * n)], dtype=float)
    return dict(
        n=n, P=P, q=np.array(d["q"], float), A=A, b=np.array(d.get("b") or [], float),
        G=G, h=np.array(d.get("h") or [], float),
        lower=bound("lower", -np.inf), upper=bound("upper", np.inf),
        quad=[(np.array(c["P"], float), np.array(c["q"], float), float(c["r"])) for c in d.get("quadratic", [])],
        raw=d,
    )


def cone_form(p):
    """min ½xᵀPx + qᵀx  s.t.  Ax = b,  Gx + s = h with s in (R+)^l x SOC^k."""
    n = p["n"]
    rows, h = [], []
    for gi, hi in zip(p["G"], p["h"]):
        rows.append(gi); h.append(hi)
    for j in range(n):
        if np.isfinite(p["upper"][j]):
            e = np.zeros(n); e[j] = 1.0; rows.append(e); h.append(p["upper"][j])
        if np.isfinite(p["lower"][j]):
            e = np.zeros(n); e[j] = -1.0; rows.append(e); h.append(-p["lower"][j])
    l = len(rows)
    socs = []
    for Pi, qi, ri in p["quad"]:
        # ½ xᵀPᵢx + qᵢᵀx + rᵢ ≤ 0 with Pᵢ = LLᵀ: ‖Lᵀx‖² ≤ 2t, t = −qᵢᵀx − rᵢ, as the cone
        # ‖(Lᵀx, t − ½)‖ ≤ t + ½.
        w, V = np.linalg.eigh(Pi)
        keep = w > 1e-12 * max(1.0, w.max(initial=0.0))
        L = V[:, keep] * np.sqrt(w[keep])
        k = L.shape[1]
        rows.append(qi); h.append(0.5 - ri)          # t + ½ = −qᵀx − r + ½
        for c in range(k):
            rows.append(-L[:, c]); h.append(0.0)      # Lᵀx
        rows.append(qi); h.append(-ri - 0.5)          # t − ½
        socs.append(k + 2)
    G = np.array(rows).reshape(-1, n)
    return G, np.array(h), l, socs


def time_hmpc(path, method, repeats, drop_quadratic=False, polish=True):
    src = path
    if drop_quadratic:
        d = json.load(open(path)); d["quadratic"] = []
        fd, src = tempfile.mkstemp(suffix=".json"); os.write(fd, json.dumps(d).encode()); os.close(fd)
    out = subprocess.run([HMPC, "qcqp", "solve", src, "--json", "--method", method, "--repeat", str(repeats),
                          "--polish", "on" if polish else "off"],
                         capture_output=True, text=True)
    if drop_quadratic:
        os.unlink(src)
    r = json.loads(out.stdout)
    return r["solve_us"], r["status"]


def time_qoco(p, repeats):
    import qoco
    G, h, l, socs = cone_form(p)
    best, status, best_total = np.inf, None, np.inf
    for _ in range(repeats):
        s = qoco.QOCO()
        s.setup(p["n"], G.shape[0], p["A"].shape[0], sp.csc_matrix(np.triu(p["P"])), p["q"],
                sp.csc_matrix(p["A"]) if p["A"].shape[0] else None, p["b"] if p["A"].shape[0] else None,
                sp.csc_matrix(G), h, l, len(socs), np.array(socs, dtype=np.int32) if socs else None,
                verbose=False, abstol=1e-8, reltol=1e-8)
        r = s.solve()
        best = min(best, r.solve_time_sec * 1e6); status = r.status
        best_total = min(best_total, (r.setup_time_sec + r.solve_time_sec) * 1e6)
    return best, status, best_total


def time_clarabel(p, repeats):
    import clarabel
    G, h, l, socs = cone_form(p)
    Aall = sp.vstack([sp.csc_matrix(p["A"]), sp.csc_matrix(G)]).tocsc()
    ball = np.concatenate([p["b"], h])
    cones = ([clarabel.ZeroConeT(p["A"].shape[0])] if p["A"].shape[0] else []) + \
            ([clarabel.NonnegativeConeT(l)] if l else []) + [clarabel.SecondOrderConeT(k) for k in socs]
    settings = clarabel.DefaultSettings(); settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-8
    best, status = np.inf, None
    for _ in range(repeats):
        solver = clarabel.DefaultSolver(sp.csc_matrix(np.triu(p["P"])), p["q"], Aall, ball, cones, settings)
        r = solver.solve()
        best = min(best, r.solve_time * 1e6); status = str(r.status)
    return best, status


def time_daqp(p, repeats):
    import daqp
    n = p["n"]
    A = np.vstack([p["A"], p["G"]]) if (p["A"].size or p["G"].size) else np.zeros((0, n))
    bu = np.concatenate([np.minimum(p["upper"], 1e30), p["b"], p["h"]])
    bl = np.concatenate([np.maximum(p["lower"], -1e30), p["b"], np.full(len(p["h"]), -1e30)])
    sense = np.concatenate([np.zeros(n), np.full(len(p["b"]), 5), np.zeros(len(p["h"]))]).astype(np.int32)
    best, status, best_total = np.inf, None, np.inf
    for _ in range(repeats):
        x, f, flag, info = daqp.solve(p["P"], p["q"], A, bu, bl, sense)
        best = min(best, info["solve_time"] * 1e6)
        best_total = min(best_total, (info["setup_time"] + info["solve_time"]) * 1e6)
        status = flag
    return best, status, best_total


def main(dirs):
    for d in dirs:
        files = sorted(glob.glob(os.path.join(d, "qcqp-*.json")))
        times = {k: [] for k in ["hmpc auto", "hmpc interior point", "hmpc interior point, no polish", "QOCO",
                                 "QOCO, setup + solve", "Clarabel", "hmpc active set, QP part",
                                 "DAQP, QP part (solve only)", "DAQP, QP part (setup + solve)"]}
        for f in files:
            p = load(f)
            times["hmpc auto"].append(time_hmpc(f, "auto", REPEATS)[0])
            times["hmpc interior point"].append(time_hmpc(f, "interior-point", REPEATS)[0])
            times["hmpc interior point, no polish"].append(
                time_hmpc(f, "interior-point", REPEATS, polish=False)[0])
            qoco_solve, _, qoco_total = time_qoco(p, REPEATS)
            times["QOCO"].append(qoco_solve)
            times["QOCO, setup + solve"].append(qoco_total)
            times["Clarabel"].append(time_clarabel(p, REPEATS)[0])
            times["hmpc active set, QP part"].append(time_hmpc(f, "auto", REPEATS, drop_quadratic=True)[0])
            daqp_solve, _, daqp_total = time_daqp(p, REPEATS)
            times["DAQP, QP part (solve only)"].append(daqp_solve)
            times["DAQP, QP part (setup + solve)"].append(daqp_total)
        ipm = np.median(times["hmpc interior point"])
        print(f"\n{d}: {len(files)} problems, median of each problem's best of {REPEATS}")
        for k, v in times.items():
            m = np.median(v)
            print(f"  {k:<32} {m:10.1f} us   {m / ipm:6.2f} x hmpc's interior point")


if __name__ == "__main__":
    main(sys.argv[1:])
