#!/usr/bin/env python3
"""Dev tool (not part of CI): verify models/reacher.xml and models/ant.xml.

Checks every compiled quantity and behavioural check of
docs/kinematics.md sections 1 (Ant) and 2 (Reacher) against our own
MJCF files, then replays the parity fixtures in tasks/tests/data/ through our
models with a plain Python port of the Gymnasium v4 step and reports the max
abs difference.  Optionally (if gymnasium is importable) it also compares our
compiled models field by field with Gymnasium's, which it only *loads* from
the installed package (nothing is copied).

Usage (throwaway venv):
    python3 -m venv /tmp/mjv
    /tmp/mjv/bin/pip install mujoco==3.17.0 gymnasium==1.2.0 numpy   # (+ imageio packaging for make_fixtures.py)
    /tmp/mjv/bin/python scripts/check_models.py

Prints one PASS/FAIL line per check and exits non-zero on any FAIL.
"""
import json
import math
import os
import sys

import mujoco
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "models")
DATA = os.path.join(ROOT, "tasks", "tests", "data")

FAILS = []
NCHECK = [0]


def report(ok, name, detail=""):
    NCHECK[0] += 1
    if not ok:
        FAILS.append(name)
    print(f"{'PASS' if ok else 'FAIL'}  {name}{('  ' + detail) if detail else ''}")


def tol_of(s):
    """Half a unit in the last printed digit of the decimal string s."""
    s = s.strip().lower()
    mant, _, exp = s.partition("e")
    exp = int(exp) if exp else 0
    dec = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (exp - dec) * 1.0001 + 1e-15


def check_vals(name, actual, expected):
    """expected: a string of space/comma separated decimals as printed in the spec."""
    exp = [e for e in expected.replace(",", " ").replace("(", " ").replace(")", " ").split()]
    act = np.atleast_1d(np.asarray(actual, dtype=float)).ravel()
    if len(exp) != len(act):
        report(False, name, f"length {len(act)} != {len(exp)}")
        return
    worst = 0.0
    ok = True
    for a, e in zip(act, exp):
        d = abs(a - float(e))
        worst = max(worst, d)
        if d > tol_of(e):
            ok = False
    report(ok, name, f"got {np.array2string(act, precision=8, separator=', ', max_line_width=10**6)}" + ("" if ok else f" want ({expected})"))


def check_quat(name, actual, expected):
    """Quaternion compare up to sign."""
    q = np.asarray(actual, dtype=float)
    e = np.array([float(x) for x in expected.replace(",", " ").split()])
    t = max(tol_of(x) for x in expected.replace(",", " ").split())
    ok = min(np.max(np.abs(q - e)), np.max(np.abs(q + e))) <= t
    report(ok, name, f"got {np.array2string(q, precision=6, separator=', ', max_line_width=10**6)}" + ("" if ok else f" want ({expected})"))


def check_eq(name, actual, expected):
    report(actual == expected, name, f"got {actual!r}" + ("" if actual == expected else f" want {expected!r}"))


def counts(m, want):
    for k, v in want.items():
        check_eq(f"{k}", getattr(m, k), v)


def options(m, timestep, integrator):
    o = m.opt
    check_vals("opt.timestep", o.timestep, timestep)
    check_eq("opt.integrator", mujoco.mjtIntegrator(o.integrator).name, integrator)
    check_vals("opt.gravity", o.gravity, "0 0 -9.81")
    check_eq("opt.solver", mujoco.mjtSolver(o.solver).name, "mjSOL_NEWTON")
    check_eq("opt.cone", mujoco.mjtCone(o.cone).name, "mjCONE_PYRAMIDAL")
    check_eq("opt.jacobian", mujoco.mjtJacobian(o.jacobian).name, "mjJAC_AUTO")
    check_eq("opt.iterations", o.iterations, 100)
    check_eq("opt.ls_iterations", o.ls_iterations, 50)
    check_vals("opt.tolerance", o.tolerance, "1e-08")
    check_vals("opt.ls_tolerance", o.ls_tolerance, "0.01")
    check_eq("opt.noslip_iterations", o.noslip_iterations, 0)
    check_vals("opt.impratio", o.impratio, "1")
    check_vals("opt.density/viscosity/wind/o_margin", [o.density, o.viscosity, *o.wind, o.o_margin], "0 0 0 0 0 0")
    check_eq("opt.disableflags/enableflags", (o.disableflags, o.enableflags), (0, 0))


def body(m, name, parent, pos, quat, mass, ipos, iquat, inertia, subtree):
    b = m.body(name)
    pname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b.parentid[0]) or "world"
    check_eq(f"body {name} parent", pname, parent)
    check_vals(f"body {name} pos", b.pos, pos)
    check_quat(f"body {name} quat", b.quat, quat)
    check_vals(f"body {name} mass", b.mass, mass)
    check_vals(f"body {name} ipos", b.ipos, ipos)
    check_quat(f"body {name} iquat", b.iquat, iquat)
    check_vals(f"body {name} inertia", b.inertia, inertia)
    check_vals(f"body {name} subtreemass", b.subtreemass, subtree)


def mjname(m, obj, i):
    return mujoco.mj_id2name(m, obj, i)


# ---------------------------------------------------------------------------------------------
def check_reacher():
    print("=== Reacher (docs/kinematics.md section 2) ===")
    m = mujoco.MjModel.from_xml_path(os.path.join(MODELS, "reacher.xml"))
    d = mujoco.MjData(m)
    counts(m, dict(nq=4, nv=4, nu=2, na=0, nbody=5, njnt=4, ngeom=10, nsite=0, ntendon=0, nmesh=0,
                   npair=0, nexclude=0, neq=0, nsensor=0, nkey=0, nnumeric=0))
    check_vals("total mass", mujoco.mj_getTotalmass(m), "0.078451852")
    options(m, "0.01", "mjINT_RK4")

    check_eq("body order", [mjname(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(m.nbody)],
             ["world", "body0", "body1", "fingertip", "target"])
    body(m, "body0", "world", "0 0 0.01", "1 0 0 0", "0.03560472", "0.05 0 0", "0.70711 0 -0.70711 0",
         "3.9176e-05 3.9176e-05 1.7383e-06", "0.07539822")
    body(m, "body1", "body0", "0.1 0 0", "1 0 0 0", "0.03560472", "0.05 0 0", "0.70711 0 -0.70711 0",
         "3.9176e-05 3.9176e-05 1.7383e-06", "0.03979351")
    body(m, "fingertip", "body1", "0.11 0 0", "1 0 0 0", "0.00418879", "0 0 0", "1 0 0 0",
         "1.6755e-07 1.6755e-07 1.6755e-07", "0.00418879")
    body(m, "target", "world", "0.1 -0.1 0.01", "1 0 0 0", "0.003053628", "0 0 0", "1 0 0 0",
         "9.8938e-08 9.8938e-08 9.8938e-08", "0.003053628")

    # geoms: name, body, type, size (radius[, half-length]) , pos, quat, contype/conaff, rgba
    G = [
        ("ground", "world", "plane", "1 1 10", "0 0 0", "1 0 0 0", (0, 0), "0.9 0.9 0.9 1"),
        ("sideS", "world", "capsule", "0.02 0.3", "0 -0.3 0.01", "0.707107 0 -0.707107 0", (0, 0), "0.9 0.4 0.6 1"),
        ("sideE", "world", "capsule", "0.02 0.3", "0.3 0 0.01", "0.707107 0.707107 0 0", (0, 0), "0.9 0.4 0.6 1"),
        ("sideN", "world", "capsule", "0.02 0.3", "0 0.3 0.01", "0.707107 0 -0.707107 0", (0, 0), "0.9 0.4 0.6 1"),
        ("sideW", "world", "capsule", "0.02 0.3", "-0.3 0 0.01", "0.707107 0.707107 0 0", (0, 0), "0.9 0.4 0.6 1"),
        ("root", "world", "cylinder", "0.011 0.01", "0 0 0.01", "0 1 0 0", (0, 0), "0.9 0.4 0.6 1"),
        ("link0", "body0", "capsule", "0.01 0.05", "0.05 0 0", "0.707107 0 -0.707107 0", (0, 1), "0 0.4 0.6 1"),
        ("link1", "body1", "capsule", "0.01 0.05", "0.05 0 0", "0.707107 0 -0.707107 0", (0, 1), "0 0.4 0.6 1"),
        ("fingertip", "fingertip", "sphere", "0.01", "0 0 0", "1 0 0 0", (0, 1), "0 0.8 0.6 1"),
        ("target", "target", "sphere", "0.009", "0 0 0", "1 0 0 0", (0, 0), "0.9 0.2 0.2 1"),
    ]
    check_eq("geom order", [mjname(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(m.ngeom)], [g[0] for g in G])
    for name, bname, typ, size, pos, quat, cc, rgba in G:
        g = m.geom(name)
        check_eq(f"geom {name} body/type", (mjname(m, mujoco.mjtObj.mjOBJ_BODY, g.bodyid[0]) or "world",
                                          mujoco.mjtGeom(g.type[0]).name),
                 (bname, "mjGEOM_" + typ.upper()))
        n = len(size.split())
        check_vals(f"geom {name} size", g.size[:n], size)
        check_vals(f"geom {name} pos", g.pos, pos)
        check_quat(f"geom {name} quat", g.quat, quat)
        check_eq(f"geom {name} contype/conaffinity/condim", (int(g.contype[0]), int(g.conaffinity[0]), int(g.condim[0])),
                 (cc[0], cc[1], 3))
        check_vals(f"geom {name} friction/margin", [*g.friction, g.margin[0]], "1 0.1 0.1 0")
        check_vals(f"geom {name} rgba", g.rgba, rgba)

    # joints
    J = [("joint0", "hinge", "body0", "0 0 1", 0, None, "0", "1", "1"),
         ("joint1", "hinge", "body1", "0 0 1", 1, "-3 3", "0", "1", "1"),
         ("target_x", "slide", "target", "1 0 0", 1, "-0.27 0.27", "0.1", "0", "0"),
         ("target_y", "slide", "target", "0 1 0", 1, "-0.27 0.27", "-0.1", "0", "0")]
    check_eq("joint order", [mjname(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)], [j[0] for j in J])
    for name, typ, bname, axis, lim, rng, q0, damp, arm in J:
        j = m.joint(name)
        check_eq(f"joint {name} type/body/limited", (mujoco.mjtJoint(j.type[0]).name,
                                                     mjname(m, mujoco.mjtObj.mjOBJ_BODY, j.bodyid[0]), int(j.limited[0])),
                 ("mjJNT_" + typ.upper(), bname, lim))
        check_vals(f"joint {name} pos/axis", [*j.pos, *j.axis], "0 0 0 " + axis)
        if rng:
            check_vals(f"joint {name} range", j.range, rng)
        check_vals(f"joint {name} qpos0/damping/armature/stiffness",
                   [j.qpos0[0], m.dof_damping[j.dofadr[0]], m.dof_armature[j.dofadr[0]], j.stiffness[0]],
                   f"{q0} {damp} {arm} 0")
    check_vals("qpos0", m.qpos0, "0 0 0.1 -0.1")

    for i, jn in enumerate(["joint0", "joint1"]):
        a = m.actuator(i)
        check_eq(f"actuator {i} name/joint/trn/dyn/gain/bias",
                 (mjname(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i), mjname(m, mujoco.mjtObj.mjOBJ_JOINT, a.trnid[0]),
                  mujoco.mjtTrn(a.trntype[0]).name, mujoco.mjtDyn(a.dyntype[0]).name,
                  mujoco.mjtGain(a.gaintype[0]).name, mujoco.mjtBias(a.biastype[0]).name),
                 (f"{jn}_motor", jn, "mjTRN_JOINT", "mjDYN_NONE", "mjGAIN_FIXED", "mjBIAS_NONE"))
        check_vals(f"actuator {i} gear/gain/ctrllimited/ctrlrange/forcelimited",
                   [a.gear[0], a.gainprm[0], a.ctrllimited[0], *a.ctrlrange, a.forcelimited[0]], "200 1 1 -1 1 0")

    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    check_vals("mass matrix row1", M[0], "1.00115 0.00040314 0 0")
    check_vals("mass matrix row2", M[1], "0.00040314 1.00018 0 0")
    check_vals("mass matrix target diag", [M[2, 2], M[3, 3], M[2, 3]], "0.00305363 0.00305363 0")
    check_vals("fingertip world pos at qpos0", d.body("fingertip").xpos, "0.21 0 0.01")
    check_vals("target world pos at qpos0", d.body("target").xpos, "0.1 -0.1 0.01")

    for label, ctrl, nsteps, qp, qv in [
        ("check A ctrl (1,1) 1.0 s", (1, 1), 100, "73.5613 3.00399 0.1 -0.1", "126.406 -1.16799e-05 0 0"),
        ("check B ctrl (1,-1) 0.5 s", (1, -1), 50, "21.3009 -3.004 0.1 -0.1", "78.6786 6.32721e-05 0 0"),
    ]:
        mujoco.mj_resetData(m, d)
        d.ctrl[:] = ctrl
        maxcon = 0
        for _ in range(nsteps):
            mujoco.mj_step(m, d)
            maxcon = max(maxcon, d.ncon)
        check_vals(f"{label} qpos", d.qpos, qp)
        check_vals(f"{label} qvel", d.qvel, qv)
        check_eq(f"{label} max ncon", maxcon, 0)
    return m


# ---------------------------------------------------------------------------------------------
LEGS = [  # (welded leg body, hip body, ankle body, hip geom, leg geom, ankle geom, sx, sy, ankle axis, ankle range)
    ("front_left_leg", "aux_1", "ankle_1_body", "aux_1_geom", "left_leg_geom", "left_ankle_geom", 1, 1, "-0.707107 0.707107 0", "0.523599 1.22173"),
    ("front_right_leg", "aux_2", "ankle_2_body", "aux_2_geom", "right_leg_geom", "right_ankle_geom", -1, 1, "0.707107 0.707107 0", "-1.22173 -0.523599"),
    ("back_leg", "aux_3", "ankle_3_body", "aux_3_geom", "back_leg_geom", "third_ankle_geom", -1, -1, "-0.707107 0.707107 0", "-1.22173 -0.523599"),
    ("right_back_leg", "aux_4", "ankle_4_body", "aux_4_geom", "rightback_leg_geom", "fourth_ankle_geom", 1, -1, "0.707107 0.707107 0", "0.523599 1.22173"),
]
# inertia-frame / capsule quats per leg as printed in the spec
LEG_QUAT = {(1, 1): "0.70711 0.5 -0.5 0", (-1, 1): "0.70711 0.5 0.5 0",
            (-1, -1): "0.70711 -0.5 0.5 0", (1, -1): "0.70711 -0.5 -0.5 0"}


def f(x):
    return "0" if x == 0 else repr(x)


def check_ant():
    print("=== Ant (docs/kinematics.md section 1) ===")
    m = mujoco.MjModel.from_xml_path(os.path.join(MODELS, "ant.xml"))
    d = mujoco.MjData(m)
    counts(m, dict(nq=15, nv=14, nu=8, na=0, nbody=14, njnt=9, ngeom=14, nsite=0, ntendon=0, nmesh=0,
                   npair=0, nexclude=0, neq=0, nsensor=0, nkey=0))
    print(f"INFO  nnumeric = {m.nnumeric} (original has 1: the unused custom init_qpos, omitted on purpose)")
    check_vals("total mass", mujoco.mj_getTotalmass(m), "0.91088008")
    options(m, "0.01", "mjINT_RK4")
    check_eq("camera track", (m.ncam, mjname(m, mujoco.mjtObj.mjOBJ_CAMERA, 0),
                              mujoco.mjtCamLight(m.cam_mode[0]).name), (1, "track", "mjCAMLIGHT_TRACKCOM"))

    names = ["world", "torso"]
    for L in LEGS:
        names += list(L[:3])
    check_eq("body order (ids 0..13)", [mjname(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(m.nbody)], names)
    body(m, "torso", "world", "0 0 0.75", "1 0 0 0", "0.3272492", "0 0 0", "1 0 0 0",
         "0.0081812 0.0081812 0.0081812", "0.9108801")
    for leg, hip, ank, _, _, _, sx, sy, _, _ in LEGS:
        q = LEG_QUAT[(sx, sy)]
        body(m, leg, "torso", "0 0 0", "1 0 0 0", "0.03915775", f"{0.1*sx} {0.1*sy} 0", q,
             "0.00056797 0.00056797 0.00011844", "0.1459077")
        body(m, hip, leg, f"{0.2*sx} {0.2*sy} 0", "1 0 0 0", "0.03915775", f"{0.1*sx} {0.1*sy} 0", q,
             "0.00056797 0.00056797 0.00011844", "0.10675")
        body(m, ank, hip, f"{0.2*sx} {0.2*sy} 0", "1 0 0 0", "0.0675922", f"{0.2*sx} {0.2*sy} 0", q,
             "0.0026748 0.0026748 0.00020943", "0.0675922")

    # geoms
    G = [("floor", "world", "plane", "40 40 40", "0 0 0", "1 0 0 0", (1, 1), "0.8 0.9 0.8 1"),
         ("torso_geom", "torso", "sphere", "0.25", "0 0 0", "1 0 0 0", (1, 0), "0.8 0.6 0.4 1")]
    for leg, hip, ank, g1, g2, g3, sx, sy, _, _ in LEGS:
        q = LEG_QUAT[(sx, sy)].replace("0.70711", "0.707107")
        G.append((g1, leg, "capsule", "0.08 0.141421", f"{0.1*sx} {0.1*sy} 0", q, (1, 0), "0.8 0.6 0.4 1"))
        G.append((g2, hip, "capsule", "0.08 0.141421", f"{0.1*sx} {0.1*sy} 0", q, (1, 0), "0.8 0.6 0.4 1"))
        G.append((g3, ank, "capsule", "0.08 0.282843", f"{0.2*sx} {0.2*sy} 0", q, (1, 0), "0.8 0.6 0.4 1"))
    check_eq("geom order", [mjname(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(m.ngeom)], [g[0] for g in G])
    for name, bname, typ, size, pos, quat, cc, rgba in G:
        g = m.geom(name)
        check_eq(f"geom {name} body/type", (mjname(m, mujoco.mjtObj.mjOBJ_BODY, g.bodyid[0]) or "world",
                                          mujoco.mjtGeom(g.type[0]).name), (bname, "mjGEOM_" + typ.upper()))
        n = len(size.split())
        check_vals(f"geom {name} size", g.size[:n], size)
        check_vals(f"geom {name} pos", g.pos, pos)
        check_quat(f"geom {name} quat", g.quat, quat)
        check_eq(f"geom {name} contype/conaffinity/condim", (int(g.contype[0]), int(g.conaffinity[0]), int(g.condim[0])),
                 (cc[0], cc[1], 3))
        check_vals(f"geom {name} friction/margin", [*g.friction, g.margin[0]], "1 0.5 0.5 0.01")
        check_vals(f"geom {name} rgba", g.rgba, rgba)
    # per-geom capsule mass formula 5*(pi r^2 2h + 4/3 pi r^3)
    r = 0.08
    check_vals("capsule mass formula (hip level, ankle)",
               [5 * (math.pi * r * r * 2 * 0.2 * math.sqrt(2) / 2 + 4 / 3 * math.pi * r ** 3),
                5 * (math.pi * r * r * 2 * 0.4 * math.sqrt(2) / 2 + 4 / 3 * math.pi * r ** 3)],
               "0.03915775 0.0675922")

    # joints
    jn = [mjname(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    check_eq("joint order", jn, ["root", "hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3", "hip_4", "ankle_4"])
    j = m.joint("root")
    check_eq("joint root type/body/limited", (mujoco.mjtJoint(j.type[0]).name, mjname(m, mujoco.mjtObj.mjOBJ_BODY, j.bodyid[0]),
                                              int(j.limited[0])), ("mjJNT_FREE", "torso", 0))
    check_vals("joint root margin/damping/armature", [j.margin[0], *m.dof_damping[0:6], *m.dof_armature[0:6]],
               "0.01 " + "0 " * 12)
    for i, (leg, hip, ank, _, _, _, sx, sy, axis, rng) in enumerate(LEGS, start=1):
        for jname, bname, ax, rg in [(f"hip_{i}", hip, "0 0 1", "-0.523599 0.523599"), (f"ankle_{i}", ank, axis, rng)]:
            j = m.joint(jname)
            check_eq(f"joint {jname} type/body/limited", (mujoco.mjtJoint(j.type[0]).name,
                                                         mjname(m, mujoco.mjtObj.mjOBJ_BODY, j.bodyid[0]), int(j.limited[0])),
                     ("mjJNT_HINGE", bname, 1))
            check_vals(f"joint {jname} pos/axis", [*j.pos, *j.axis], "0 0 0 " + ax)
            check_vals(f"joint {jname} range", j.range, rg)
            dof = j.dofadr[0]
            check_vals(f"joint {jname} damping/armature/margin/stiffness/frictionloss/ref",
                       [m.dof_damping[dof], m.dof_armature[dof], j.margin[0], j.stiffness[0], m.dof_frictionloss[dof], j.qpos0[0]],
                       "1 1 0 0 0 0")
            check_vals(f"joint {jname} solref/solimp", [*j.solref, *j.solimp], "0.02 1 0.9 0.95 0.001 0.5 2")
    check_vals("qpos0", m.qpos0, "0 0 0.75 1 0 0 0 0 0 0 0 0 0 0 0")

    order = ["hip_4", "ankle_4", "hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3"]
    for i, jname in enumerate(order):
        a = m.actuator(i)
        check_eq(f"actuator {i} name/joint/trn/dyn/gain/bias",
                 (mjname(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i), mjname(m, mujoco.mjtObj.mjOBJ_JOINT, a.trnid[0]),
                  mujoco.mjtTrn(a.trntype[0]).name, mujoco.mjtDyn(a.dyntype[0]).name,
                  mujoco.mjtGain(a.gaintype[0]).name, mujoco.mjtBias(a.biastype[0]).name),
                 (f"{jname}_motor", jname, "mjTRN_JOINT", "mjDYN_NONE", "mjGAIN_FIXED", "mjBIAS_NONE"))
        check_vals(f"actuator {i} gear/gain/ctrllimited/ctrlrange/forcelimited",
                   [a.gear[0], a.gainprm[0], a.ctrllimited[0], *a.ctrlrange, a.forcelimited[0]], "150 1 1 -1 1 0")

    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    check_vals("mass matrix diagonal at qpos0", np.diag(M),
               "0.91088 0.91088 0.91088 0.12969 0.12969 0.24942 1.0257 1.0081 1.0257 1.0081 1.0257 1.0081 1.0257 1.0081")

    # 1.9 settle table (zero ctrl, plain mj_step)
    table = {10: ("0.765707", "0.8808", 0), 25: ("0.63238", "1.202", 0), 50: ("0.592979", "1.0567", 0),
             100: ("0.565729", "0.968", 4), 150: ("0.5631", "0.96011", 4), 200: ("0.560727", "0.95283", 4),
             500: ("0.543759", "0.90274", 4), 1000: ("0.492861", "0.76829", 4), 2000: ("0.382481", "0.52356", 4)}
    mujoco.mj_resetData(m, d)
    for k in range(1, 2001):
        mujoco.mj_step(m, d)
        if k in table:
            z, a1, nc = table[k]
            t = f"{k * 0.01:g} s"
            check_vals(f"settle {t} torso z / ankle_1 / hip_1", [d.qpos[2], d.qpos[8], d.qpos[7]], f"{z} {a1} 0")
            check_eq(f"settle {t} ncon", d.ncon, nc)
        if k == 200:
            check_vals("settle 2 s full qpos", d.qpos, "0 0 0.56073 1 0 0 0 0 0.95283 0 -0.95283 0 -0.95283 0 0.95283")
            check_vals("settle 2 s whole-body COM z", d.subtree_com[0][2], "0.4923")
            check_vals("settle 2 s max |qvel|", np.max(np.abs(d.qvel)), "0.0147")
            cg = sorted(mjname(m, mujoco.mjtObj.mjOBJ_GEOM, c.geom2 if c.geom1 == 0 else c.geom1) for c in d.contact[:d.ncon])
            check_eq("settle 2 s contact geoms", cg, sorted(["left_ankle_geom", "right_ankle_geom", "third_ankle_geom", "fourth_ankle_geom"]))
            check_vals("settle 2 s contact dist", [c.dist for c in d.contact[:d.ncon]], " ".join(["0.019659"] * 4))
            check_vals("settle 2 s contact includemargin", [c.includemargin for c in d.contact[:d.ncon]], " ".join(["0.02"] * 4))
            ank = [d.qpos[8], d.qpos[10], d.qpos[12], d.qpos[14]]
            sym = max(abs(ank[0] - ank[3]), abs(ank[0] + ank[1]), abs(ank[0] + ank[2]), *np.abs(d.qpos[[7, 9, 11, 13]]))
            report(sym < 1e-12, "settle 2 s symmetry ankle_1 = ankle_4 = -ankle_2 = -ankle_3, hips 0",
                   f"max asymmetry {sym:.3g}")
    # spec prose says the ankles "rest on their 30 deg limit (0.523599)"; the soft limit is slightly
    # penetrated (table: 0.52356), so allow 1e-4 here.
    report(abs(abs(d.qpos[8]) - 0.523599) < 1e-4, "settle 20 s ankle at its 30 deg limit (+-1e-4)", f"got {d.qpos[8]:.8f}")

    # start from the (unused) custom init_qpos of the original file
    mujoco.mj_resetData(m, d)
    d.qpos[:] = [0, 0, 0.55, 1, 0, 0, 0, 0, 1, 0, -1, 0, -1, 0, 1]
    for _ in range(200):
        mujoco.mj_step(m, d)
    check_vals("from custom init_qpos: torso z at 2 s", d.qpos[2], "0.56754")
    return m


# ---------------------------------------------------------------------------------------------
def compare_with_gymnasium(ours, xml_name):
    """Field-by-field and trajectory bit-identity against Gymnasium's installed model (loaded, never copied)."""
    import importlib.util
    spec = importlib.util.find_spec("gymnasium")
    if spec is None:
        print(f"SKIP  bit-identity vs gymnasium {xml_name} (gymnasium not installed)")
        return
    path = os.path.join(os.path.dirname(spec.origin), "envs", "mujoco", "assets", xml_name)
    ref = mujoco.MjModel.from_xml_path(path)
    fields = ["body_parentid", "body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass", "body_inertia",
              "body_subtreemass", "jnt_type", "jnt_bodyid", "jnt_pos", "jnt_axis", "jnt_range", "jnt_limited",
              "jnt_margin", "jnt_stiffness", "jnt_solref", "jnt_solimp", "qpos0", "qpos_spring", "dof_damping", "dof_armature",
              "dof_frictionloss", "dof_invweight0", "geom_type", "geom_bodyid", "geom_size", "geom_pos", "geom_quat",
              "geom_contype", "geom_conaffinity", "geom_condim", "geom_friction", "geom_margin", "geom_gap",
              "geom_solref", "geom_solimp", "geom_solmix", "geom_priority", "geom_rgba", "geom_rbound",
              "actuator_trntype", "actuator_trnid", "actuator_gear", "actuator_gainprm", "actuator_biasprm",
              "actuator_ctrllimited", "actuator_ctrlrange", "actuator_forcelimited", "actuator_dyntype"]
    bad = [fn for fn in fields if not np.array_equal(getattr(ours, fn), getattr(ref, fn))]
    for fn in ["timestep", "integrator", "gravity", "solver", "cone", "iterations", "ls_iterations", "tolerance",
               "ls_tolerance", "impratio", "o_margin", "disableflags", "enableflags"]:
        if not np.array_equal(getattr(ours.opt, fn), getattr(ref.opt, fn)):
            bad.append("opt." + fn)
    report(not bad, f"bit-identical compiled fields vs gymnasium {xml_name} ({len(fields) + 13} fields)",
           "" if not bad else f"differ: {bad}")
    # 3 s trajectory with random ctrl, bit-identical?
    rng = np.random.default_rng(7)
    dm, dr = mujoco.MjData(ours), mujoco.MjData(ref)
    worst = 0.0
    for k in range(300):
        u = rng.uniform(-1.2, 1.2, ours.nu) if k >= 100 else np.zeros(ours.nu)
        dm.ctrl[:] = u
        dr.ctrl[:] = u
        mujoco.mj_step(ours, dm)
        mujoco.mj_step(ref, dr)
        worst = max(worst, np.max(np.abs(dm.qpos - dr.qpos)), np.max(np.abs(dm.qvel - dr.qvel)))
    report(worst == 0.0, f"bit-identical 3 s trajectory vs gymnasium {xml_name}", f"max |diff| = {worst:.3g}")


# ---------------------------------------------------------------------------------------------
# Plain Python ports of the Gymnasium v4 step, run on OUR models, compared with the fixtures.
def replay_reacher(m, case):
    d = mujoco.MjData(m)
    d.qpos[:] = case["initial_qpos"]
    d.qvel[:] = case["initial_qvel"]
    mujoco.mj_forward(m, d)
    out = []
    for st in case["steps"]:
        a = np.asarray(st["action"], dtype=np.float64)
        vec = d.body("fingertip").xpos - d.body("target").xpos      # measured BEFORE the step (v4)
        reward_dist = -np.linalg.norm(vec)
        reward_ctrl = -np.square(a).sum()                           # unclipped action
        d.ctrl[:] = a                                               # MuJoCo clamps to ctrlrange
        mujoco.mj_step(m, d, nstep=2)
        mujoco.mj_rnePostConstraint(m, d)
        th = d.qpos[:2]
        obs = np.concatenate([np.cos(th), np.sin(th), d.qpos[2:], d.qvel[:2],
                              d.body("fingertip").xpos - d.body("target").xpos])
        out.append(dict(obs=obs, reward=reward_dist + reward_ctrl, reward_dist=reward_dist, reward_ctrl=reward_ctrl,
                        qpos=d.qpos.copy(), qvel=d.qvel.copy(), terminated=False))
    return out


def replay_ant(m, case):
    d = mujoco.MjData(m)
    d.qpos[:] = case["initial_qpos"]
    d.qvel[:] = case["initial_qvel"]
    mujoco.mj_forward(m, d)
    dt = m.opt.timestep * 5
    out = []
    for st in case["steps"]:
        a = np.asarray(st["action"], dtype=np.float64)
        xy0 = d.body("torso").xpos[:2].copy()
        d.ctrl[:] = a
        mujoco.mj_step(m, d, nstep=5)
        mujoco.mj_rnePostConstraint(m, d)
        xy1 = d.body("torso").xpos[:2].copy()
        v = (xy1 - xy0) / dt
        state = np.concatenate([d.qpos, d.qvel])
        healthy = bool(np.isfinite(state).all() and 0.2 <= state[2] <= 1.0)
        survive = 1.0  # float(healthy or terminate_when_unhealthy) * 1.0 -- always 1 with defaults
        ctrl_cost = 0.5 * np.sum(np.square(a))
        obs = np.concatenate([d.qpos[2:], d.qvel])
        out.append(dict(obs=obs, reward=v[0] + survive - ctrl_cost, reward_forward=v[0], reward_ctrl=-ctrl_cost,
                        reward_survive=survive, x_velocity=v[0], y_velocity=v[1], x_position=xy1[0], y_position=xy1[1],
                        qpos=d.qpos.copy(), qvel=d.qvel.copy(), terminated=not healthy))
    return out


def check_fixtures(models):
    print("=== Fixture replay through our models (plain Python v4 step) ===")
    for fname, key, fn in [("reacher_v4.json", "reacher", replay_reacher), ("ant_v4.json", "ant", replay_ant)]:
        path = os.path.join(DATA, fname)
        if not os.path.exists(path):
            report(False, f"fixture {fname} present")
            continue
        fx = json.load(open(path))
        worst = {}
        term_ok = True
        for case in fx["cases"]:
            mine = fn(models[key], case)
            for st, me in zip(case["steps"], mine):
                for k, v in me.items():
                    if k == "terminated":
                        term_ok &= (v == st["terminated"])
                        continue
                    ref = st["info"][k] if k in st.get("info", {}) and k not in st else st[k]
                    dd = float(np.max(np.abs(np.asarray(v) - np.asarray(ref))))
                    worst[k] = max(worst.get(k, 0.0), dd)
        overall = max(worst.values())
        report(overall <= 1e-9 and term_ok, f"{fname}: our model + Python step vs gymnasium",
               f"max |diff| = {overall:.3g}; per field: " + ", ".join(f"{k} {v:.2g}" for k, v in worst.items()))


def check_pendulum_fixture():
    path = os.path.join(DATA, "pendulum_v1.json")
    if not os.path.exists(path):
        report(False, "fixture pendulum_v1.json present")
        return
    fx = json.load(open(path))
    worst = 0.0
    for case in fx["cases"]:
        th, thdot = np.array(case["initial_state"], dtype=np.float64)  # np.float64, as env.state is
        for st in case["steps"]:
            u = np.clip(np.float32(st["action"][0]), np.float32(-2.0), np.float32(2.0))
            an = ((th + np.pi) % (2 * np.pi)) - np.pi
            cost = an ** 2 + 0.1 * thdot ** 2 + 0.001 * (u ** 2)
            nthdot = np.clip(thdot + (3 * 10.0 / 2 * np.sin(th) + 3.0 * u) * 0.05, -8, 8)
            th, thdot = th + nthdot * 0.05, nthdot
            obs = np.array([np.cos(th), np.sin(th), thdot], dtype=np.float32)
            worst = max(worst, abs(-cost - st["reward"]), abs(th - st["state"][0]), abs(thdot - st["state"][1]),
                        float(np.max(np.abs(obs - np.asarray(st["obs"], dtype=np.float32)))))
    report(worst == 0.0, "pendulum_v1.json: Python re-implementation vs gymnasium", f"max |diff| = {worst:.3g}")


def main():
    r = check_reacher()
    compare_with_gymnasium(r, "reacher.xml")
    a = check_ant()
    compare_with_gymnasium(a, "ant.xml")
    check_fixtures({"reacher": r, "ant": a})
    check_pendulum_fixture()
    print(f"\n{NCHECK[0] - len(FAILS)} passed, {len(FAILS)} failed")
    if FAILS:
        print("failed:", FAILS)
    sys.exit(1 if FAILS else 0)


if __name__ == "__main__":
    main()
