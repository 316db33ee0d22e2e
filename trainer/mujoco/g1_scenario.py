#!/usr/bin/env python3
"""Plays one scenario of `bk_trainer::mujoco` in MuJoCo: ASAP's G1 MJCF with box
soles like the rapier world's, the drivers' explicit PD computed in Python
every MuJoCo step (1 kHz by default) from the command of the current 5 ms tick,
clipped to the same torque-speed envelope, the motors' armature, viscous and
dry friction as MuJoCo's per-DoF terms. Reads a JSON list of scenarios (argv[2]),
writes the list of trajectories as JSON (argv[3]); argv[1] is the MJCF file.

Usage: g1_scenario.py MJCF SCENARIO.json OUT.json
"""
import json
import os
import re
import sys

import mujoco
import numpy as np


def load_model(mjcf, sc):
    with open(mjcf) as f:
        xml = f.read()
    mesh_dir = os.path.join(os.path.dirname(os.path.abspath(mjcf)), "meshes")
    xml = re.sub(r'meshdir="[^"]*"', 'meshdir="%s"' % mesh_dir, xml, count=1)
    if sc["pinned"]:
        xml = re.sub(r'<joint name="floating_base_joint"[^>]*/>', "", xml, count=1)
    hx, hy, hz = sc["sole_half_extents"]
    cx, cy, cz = sc["sole_center"]
    mu = sc["ground_friction"]
    for side in ("left", "right"):
        tag = re.search(r'<body name="%s_ankle_roll_link"[^>]*>' % side, xml)
        sole = ('<geom name="%s_sole" type="box" size="%g %g %g" pos="%g %g %g" '
                'friction="%g 0.005 0.0001" rgba="0.9 0.3 0.1 1"/>' % (side, hx, hy, hz, cx, cy, cz, mu))
        xml = xml[: tag.end()] + sole + xml[tag.end():]
    m = mujoco.MjModel.from_xml_string(xml)
    m.opt.timestep = sc["physics_dt"]
    soles = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, s + "_sole") for s in ("left", "right")}
    floor = 0
    for g in range(m.ngeom):
        on = g in soles or g == floor
        m.geom_contype[g] = 1 if g in soles else (2 if g == floor else 0)
        m.geom_conaffinity[g] = 2 if g in soles else (1 if g == floor else 0)
        if not on:
            m.geom_contype[g] = 0
            m.geom_conaffinity[g] = 0
    m.geom_friction[floor][0] = mu
    return m


def joint_ids(m, names):
    jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    if min(jid) < 0:
        missing = [n for n, j in zip(names, jid) if j < 0]
        raise SystemExit("joints missing from the MJCF: %s" % missing)
    return jid


def torque_limit(d, dq, tau):
    if tau * dq < 0.0:
        return min(d["count"] * d["y2"], d["effort"])
    peak = d["count"] * d["y1"]
    x2 = min(d["x2"], d["velocity_limit"])
    s = abs(dq)
    if s <= d["x1"]:
        avail = peak
    elif x2 > d["x1"]:
        avail = max(peak * (x2 - s) / (x2 - d["x1"]), 0.0)
    else:
        avail = 0.0
    return min(avail, d["effort"])


def main():
    mjcf, sc_path, out_path = sys.argv[1:4]
    with open(sc_path) as f:
        scenarios = json.load(f)
    out = [play(mjcf, sc) for sc in scenarios]
    with open(out_path, "w") as f:
        json.dump(out, f)


def play(mjcf, sc):
    m = load_model(mjcf, sc)
    d = mujoco.MjData(m)
    drives = sc["drives"]
    jid = joint_ids(m, [j["name"] for j in drives])
    qadr = [m.jnt_qposadr[j] for j in jid]
    vadr = [m.jnt_dofadr[j] for j in jid]
    for k, j in enumerate(drives):
        if sc["motor_inertia_and_friction"]:
            m.dof_armature[vadr[k]] = j["armature"]
            m.dof_damping[vadr[k]] = j["damping"]
            m.dof_frictionloss[vadr[k]] = j["frictionloss"]
    # The actuators in the MJCF's order are the joints': map each to its joint.
    act_of = {}
    for a in range(m.nu):
        act_of[m.actuator_trnid[a][0]] = a
    acts = [act_of[j] for j in jid]
    pos, quat = sc["base_position"], sc["base_quat"]
    if sc["pinned"]:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
        m.body_pos[b] = pos
        m.body_quat[b] = quat
    else:
        d.qpos[0:3] = pos
        d.qpos[3:7] = quat
    for k in range(len(drives)):
        d.qpos[qadr[k]] = sc["q0"][k]
        d.qvel[vadr[k]] = sc["dq0"][k]
    mujoco.mj_forward(m, d)
    sub = int(round(sc["tick_dt"] / sc["physics_dt"]))
    q_out, base_pos, base_quat, tau_out = [], [], [], []
    for c in sc["commands"]:
        for _ in range(sub):
            for k, j in enumerate(drives):
                q = d.qpos[qadr[k]]
                dq = d.qvel[vadr[k]]
                tau = c["kp"][k] * (c["q"][k] - q) + c["kd"][k] * (c["dq"][k] - dq) + c["tau_ff"][k]
                lim = torque_limit(j, dq, tau)
                d.ctrl[acts[k]] = float(np.clip(tau, -lim, lim))
            mujoco.mj_step(m, d)
        q_out.append([float(d.qpos[a]) for a in qadr])
        tau_out.append([float(d.ctrl[a]) for a in acts])
        if sc["pinned"]:
            base_pos.append(list(map(float, pos)))
            base_quat.append(list(map(float, quat)))
        else:
            base_pos.append([float(x) for x in d.qpos[0:3]])
            base_quat.append([float(x) for x in d.qpos[3:7]])
    return {"engine": "mujoco " + mujoco.__version__, "q": q_out, "tau": tau_out,
            "base_position": base_pos, "base_quat": base_quat}


if __name__ == "__main__":
    main()
