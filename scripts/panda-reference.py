#!/usr/bin/env python3
"""Independent reference values for the Franka Panda, computed with pinocchio, for hmpc's tests.

Loads models/panda/panda.urdf (no meshes), locks both finger joints at 0.04 m ("open", as in
hmpc's model; see models/panda/README.md) with pin.buildReducedModel, so the reduced model has
the 7 arm joints panda_joint1..7 in that order, and writes tests/data/panda_pinocchio.json.

Run it in a virtual environment with the pinocchio version the committed JSON was made with:

    python3 -m venv /tmp/pandaenv
    /tmp/pandaenv/bin/pip install pin==4.1.0        # pulls numpy
    /tmp/pandaenv/bin/python scripts/panda-reference.py

Gravity is pinocchio's default, (0, 0, -9.81) m/s^2 in the world (= panda_link0) frame.

Cases: "ready" q = [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4], qd = qdd = 0; "zero" q = qd = qdd = 0;
"random1".."random3" drawn from numpy.random.default_rng(seed=7), per case in this order:
q ~ U(lower + 0.05, upper - 0.05) per joint, qd ~ U(-1.5, 1.5)^7, qdd ~ U(-3, 3)^7. The drawn
numbers are written into the JSON, so the tests do not depend on numpy's generator.

Per case: q, qd, qdd; mass_matrix = crba (symmetrised, list of rows); bias = nonLinearEffects
= C(q, qd) qd + g(q); tau = rnea(q, qd, qdd); gravity = computeGeneralizedGravity;
kinetic_energy = 0.5 qd^T M qd; potential_energy = computePotentialEnergy (sum of m g z_com
over the moving bodies, z from the world origin; the fixed panda_link0 is not included); and
two task points, each with the world position, the 3 x 7 linear Jacobian in
LOCAL_WORLD_ALIGNED and bias = Jdot qd (classical linear acceleration of the point at qdd = 0,
no gravity):
  "ee":    the point (0, 0, 0.1034) of the panda_hand frame (franka's panda_hand_tcp),
  "elbow": the origin of the panda_link4 frame.
The script also checks itself (asserts): nq == 7, M symmetric positive definite,
rnea - M qdd - nle ~ 0, gravity == rnea(q, 0, 0), and the Jacobian and J̇q̇ against central
finite differences of the position along a path q(t) = q + t qd + t^2/2 qdd.
"""
import json
import math
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "models" / "panda" / "panda.urdf"
OUT = ROOT / "tests" / "data" / "panda_pinocchio.json"

ARM = [f"panda_joint{k}" for k in range(1, 8)]
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
FINGER_LOCK = 0.04
TCP_OFFSET = 0.1034
SEED = 7
MARGIN = 0.05
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def build():
    full = pin.buildModelFromUrdf(str(URDF))
    qref = pin.neutral(full)
    lock = []
    for name in FINGERS:
        jid = full.getJointId(name)
        assert jid < full.njoints, name
        qref[full.joints[jid].idx_q] = FINGER_LOCK
        lock.append(jid)
    model = pin.buildReducedModel(full, lock, qref)
    assert model.nq == 7 and model.nv == 7, (model.nq, model.nv)
    assert list(model.names)[1:] == ARM, list(model.names)
    hand = model.frames[model.getFrameId("panda_hand")]
    ee = pin.Frame(
        "ee",
        hand.parentJoint,
        model.getFrameId("panda_hand"),
        hand.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, TCP_OFFSET])),
        pin.FrameType.OP_FRAME,
    )
    model.addFrame(ee)
    return full, model


def point(model, data, fid, q, qd):
    """Position, 3 x n linear Jacobian (LOCAL_WORLD_ALIGNED) and Jdot qd of a frame origin."""
    pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    pos = data.oMf[fid].translation.copy()
    bias = pin.getFrameClassicalAcceleration(model, data, fid, LWA).linear.copy()
    jac = pin.computeFrameJacobian(model, data, q, fid, LWA)[:3, :].copy()
    return pos, jac, bias


def position(model, data, fid, q):
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[fid].translation.copy()


def case(model, data, name, q, qd, qdd, fids):
    q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
    mm = pin.crba(model, data, q).copy()
    asym = np.abs(mm - mm.T).max()
    mm = 0.5 * (mm + mm.T)
    eig = np.linalg.eigvalsh(mm)
    assert eig.min() > 0.0, (name, eig)
    nle = pin.nonLinearEffects(model, data, q, qd).copy()
    tau = pin.rnea(model, data, q, qd, qdd).copy()
    grav = pin.computeGeneralizedGravity(model, data, q).copy()
    res = np.abs(tau - mm @ qdd - nle).max()
    assert res < 1e-10, (name, res)
    assert np.abs(grav - pin.rnea(model, data, q, np.zeros(7), np.zeros(7))).max() < 1e-12
    ke = 0.5 * qd @ mm @ qd
    assert abs(ke - pin.computeKineticEnergy(model, data, q, qd)) < 1e-12 * max(1.0, ke)
    pe = float(pin.computePotentialEnergy(model, data, q))
    tasks, fd_err = {}, 0.0
    for tname, fid in fids.items():
        pos, jac, bias = point(model, data, fid, q, qd)
        # Finite-difference checks along q(t) = q + t qd + t^2/2 qdd:
        # dp/dt = J qd, d2p/dt2 = J qdd + Jdot qd.
        h = 1e-4
        path = lambda t: position(model, data, fid, q + t * qd + 0.5 * t * t * qdd)
        p_m, p_0, p_p = path(-h), path(0.0), path(h)
        vel_fd = (p_p - p_m) / (2 * h)
        acc_fd = (p_p - 2 * p_0 + p_m) / (h * h)
        fd_err = max(fd_err, np.abs(vel_fd - jac @ qd).max(), np.abs(acc_fd - jac @ qdd - bias).max())
        # Jacobian columns one by one.
        for k in range(7):
            e = np.zeros(7)
            e[k] = h
            col = (position(model, data, fid, q + e) - position(model, data, fid, q - e)) / (2 * h)
            fd_err = max(fd_err, np.abs(col - jac[:, k]).max())
        tasks[tname] = {"position": pos.tolist(), "jacobian": jac.tolist(), "bias": bias.tolist()}
    assert fd_err < 1e-6, (name, fd_err)
    print(
        f"{name:8s} M asym {asym:.1e}  eig [{eig.min():.4g}, {eig.max():.4g}]  "
        f"|rnea-Mqdd-nle| {res:.1e}  fd {fd_err:.1e}  KE {ke:.6g}  PE {pe:.6g}  "
        f"ee {np.round(tasks['ee']['position'], 6).tolist()}  elbow {np.round(tasks['elbow']['position'], 6).tolist()}",
        file=sys.stderr,
    )
    return {
        "name": name,
        "q": q.tolist(),
        "qd": qd.tolist(),
        "qdd": qdd.tolist(),
        "mass_matrix": mm.tolist(),
        "bias": nle.tolist(),
        "tau": tau.tolist(),
        "gravity": grav.tolist(),
        "kinetic_energy": float(ke),
        "potential_energy": pe,
        "tasks": tasks,
    }


def main():
    full, model = build()
    data = model.createData()
    fids = {"ee": model.getFrameId("ee"), "elbow": model.getFrameId("panda_link4")}
    lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    z = [0.0] * 7
    cases = [
        ("ready", [0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4], z, z),
        ("zero", z, z, z),
    ]
    rng = np.random.default_rng(seed=SEED)
    for k in range(1, 4):
        q = rng.uniform(lo + MARGIN, hi - MARGIN)
        qd = rng.uniform(-1.5, 1.5, 7)
        qdd = rng.uniform(-3.0, 3.0, 7)
        cases.append((f"random{k}", q, qd, qdd))
    print(
        f"pinocchio {pin.__version__}: full nq {full.nq}, reduced nq {model.nq}, "
        f"total mass (moving) {pin.computeTotalMass(model):.6f} kg",
        file=sys.stderr,
    )
    out = {
        "source": (
            f"pinocchio {pin.__version__} (pip package pin); urdf models/panda/panda.urdf; "
            f"panda_finger_joint1 and panda_finger_joint2 locked at {FINGER_LOCK} m "
            f"(pin.buildReducedModel); gravity (0, 0, -9.81); ee = panda_hand frame point "
            f"(0, 0, {TCP_OFFSET}); elbow = panda_link4 frame origin; jacobians and biases "
            f"LOCAL_WORLD_ALIGNED; random cases numpy default_rng(seed={SEED}); "
            f"made by scripts/panda-reference.py"
        ),
        "joint_names": ARM,
        "cases": [case(model, data, *c, fids) for c in cases],
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with open(OUT, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {OUT}", file=sys.stderr)


if __name__ == "__main__":
    main()
