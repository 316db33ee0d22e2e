#!/usr/bin/env python3
"""MuJoCo side of the actuator cross-check (`bk_trainer::mujoco`) and of
sim-to-sim (`bk_tools::sim2sim`): ASAP's G1 MJCF with box soles like the
rapier world's, the motor drivers' explicit PD computed here every MuJoCo step
(1 kHz) from the command of the current 5 ms tick and clipped to the same
torque-speed envelope, the motors' armature, viscous and dry friction as
MuJoCo's per-DoF terms.

Usage:
  g1_mujoco.py scenario MJCF SCENARIOS.json OUT.json
      plays a JSON list of scenarios, writes the list of trajectories;
  g1_mujoco.py live
      a G1 (and a regulation ball, a free sphere) driven one tick at a time:
      JSON lines {"init": {...}} (an optional "plant": {"geometry", "joints",
      "envelope", "friction"} for the held-out set-ups), {"release":
      {"base_position", "base_quat", "q", "ball"}} or {"release": {"set_down":
      {...}}} (see `G1.set_down`), {"quit": {}}, and binary steps (see `live`); every
      request but quit is answered with the state after it, binary. Until
      `release` the pelvis is welded where `init` puts it (a gantry).
"""
import json
import time
import os
import re
import sys

import mujoco
import numpy as np


def torque_limits(env, dq, tau):
    """Each drive's largest torque at joint speed dq in the direction of tau
    (vectorised over the drives; `env` holds the envelope arrays)."""
    opposite = np.minimum(env["count"] * env["y2"], env["effort"])
    peak = env["count"] * env["y1"]
    x1 = env["x1"]
    x2 = np.minimum(env["x2"], env["velocity_limit"])
    s = np.abs(dq)
    falling = x2 > x1
    span = np.where(falling, x2 - x1, 1.0)
    ramp = np.where(falling, np.maximum(peak * (x2 - s) / span, 0.0), 0.0)
    avail = np.minimum(np.where(s <= x1, peak, ramp), env["effort"])
    return np.where(tau * dq < 0.0, opposite, avail)


def g1_xml(mjcf, c):
    """The MJCF text with absolute mesh paths and a box sole under each foot."""
    with open(mjcf) as f:
        xml = f.read()
    mesh_dir = os.path.join(os.path.dirname(os.path.abspath(mjcf)), "meshes")
    xml = re.sub(r'meshdir="[^"]*"', 'meshdir="%s"' % mesh_dir, xml, count=1)
    hx, hy, hz = c["sole_half_extents"]
    cx, cy, cz = c["sole_center"]
    mu = c["ground_friction"]
    for side in ("left", "right"):
        tag = re.search(r'<body name="%s_ankle_roll_link"[^>]*>' % side, xml)
        sole = ('<geom name="%s_sole" type="box" size="%g %g %g" pos="%g %g %g" '
                'friction="%g 0.005 0.0001"/>' % (side, hx, hy, hz, cx, cy, cz, mu))
        xml = xml[: tag.end()] + sole + xml[tag.end():]
    return xml


def only_soles_collide(m, mu, ball_geom=-1):
    """Soles (and the ball) against the floor (geom 0) and each other; nothing else."""
    soles = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, s + "_sole"): s for s in ("left", "right")}
    for k in range(m.ngeom):
        if k in soles or k == ball_geom:
            m.geom_contype[k], m.geom_conaffinity[k] = 1, 3 if k == ball_geom else 2
        elif k == 0:
            m.geom_contype[k], m.geom_conaffinity[k] = 2, 1
        else:
            m.geom_contype[k], m.geom_conaffinity[k] = 0, 0
    m.geom_friction[0][0] = mu
    return soles


def published_contacts(m, mu, ball_geom):
    """The MJCF's contact geometry as published (its own contype and
    conaffinity: ASAP's four spheres under each foot), the box soles beside
    it; the floor and every foot geom at friction mu (MuJoCo takes the larger
    of two geoms' frictions). Returns each foot's colliding geoms -> side."""
    feet = {}
    for side in ("left", "right"):
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, side + "_ankle_roll_link")
        for k in range(m.ngeom):
            if k != ball_geom and m.geom_bodyid[k] == body and (m.geom_contype[k] or m.geom_conaffinity[k]):
                feet[k] = side
    m.geom_friction[0][0] = mu
    for k in feet:
        m.geom_friction[k][0] = mu
    return feet


def lowest_point(m, d, geoms):
    """The lowest world z of the geoms (spheres and boxes; others by their
    bounding radius)."""
    low = np.inf
    for k in geoms:
        c, size = d.geom_xpos[k], m.geom_size[k]
        if m.geom_type[k] == mujoco.mjtGeom.mjGEOM_BOX:
            rot = d.geom_xmat[k].reshape(3, 3)
            for sx in (-1, 1):
                for sy in (-1, 1):
                    for sz in (-1, 1):
                        low = min(low, (c + rot @ (size * [sx, sy, sz]))[2])
        elif m.geom_type[k] == mujoco.mjtGeom.mjGEOM_SPHERE:
            low = min(low, c[2] - size[0])
        else:
            low = min(low, c[2] - m.geom_rbound[k])
    return low


def quat_between(a, b):
    """The shortest rotation (w, x, y, z) taking unit vector a to unit vector b."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    half = np.arctan2(s, c) / 2
    return np.concatenate(([np.cos(half)], np.sin(half) * axis / s))


def command_arrays(c):
    """A tick's command (lists from JSON) as float64 arrays."""
    return {k: np.asarray(c[k], dtype=np.float64) for k in ("q", "dq", "kp", "kd", "tau_ff")}


class Drives:
    """The 23 drives on a model: joint addresses, actuators, motor terms."""

    def __init__(self, m, drives, joints="ours", envelope=True):
        """joints: "ours" (each motor's armature, viscous and dry friction as
        our actuator model has them), "published" (the MJCF's own joint terms,
        none in ASAP's) or "unitree" (unitree_mujoco's G1: armature 0.01,
        damping 0.05, frictionloss 0.2 on every joint); envelope: clip the PD
        torque to our torque-speed envelope (else only to the effort limit)."""
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j["name"]) for j in drives]
        if min(jid) < 0:
            missing = [j["name"] for j, i in zip(drives, jid) if i < 0]
            raise SystemExit("joints missing from the MJCF: %s" % missing)
        self.drives = drives
        self.qadr = [m.jnt_qposadr[j] for j in jid]
        self.vadr = [m.jnt_dofadr[j] for j in jid]
        act_of = {m.actuator_trnid[a][0]: a for a in range(m.nu)}
        self.acts = [act_of[j] for j in jid]
        self.qadr = np.array(self.qadr)
        self.vadr = np.array(self.vadr)
        self.acts = np.array(self.acts)
        self.env = {k: np.array([float(j[k]) for j in drives])
                    for k in ("count", "y1", "y2", "x1", "x2", "velocity_limit", "effort")}
        self.tau = np.zeros(len(drives))
        self.envelope = envelope
        if joints not in ("ours", "published", "unitree"):
            raise SystemExit("joints: expected ours, published or unitree, got %r" % joints)
        for k, j in enumerate(drives):
            if joints == "ours":
                terms = (j["armature"], j["damping"], j["frictionloss"])
            elif joints == "unitree":
                terms = (0.01, 0.05, 0.2)
            else:
                continue
            v = self.vadr[k]
            m.dof_armature[v], m.dof_damping[v], m.dof_frictionloss[v] = terms

    def apply(self, d, c):
        """The drivers' explicit PD from the command c, clipped, into d.ctrl
        (numpy over the 23 drives: this runs every MuJoCo step)."""
        q = d.qpos[self.qadr]
        dq = d.qvel[self.vadr]
        tau = c["kp"] * (c["q"] - q) + c["kd"] * (c["dq"] - dq) + c["tau_ff"]
        tau = np.where(np.isfinite(tau), tau, 0.0)
        lim = torque_limits(self.env, dq, tau) if self.envelope else self.env["effort"]
        self.tau = np.clip(tau, -lim, lim)
        d.ctrl[self.acts] = self.tau

    def q(self, d):
        return [float(d.qpos[a]) for a in self.qadr]

    def dq(self, d):
        return [float(d.qvel[a]) for a in self.vadr]


# ---------------------------------------------------------------- scenarios

def play(mjcf, sc):
    xml = g1_xml(mjcf, sc)
    if sc["pinned"]:
        xml = re.sub(r'<joint name="floating_base_joint"[^>]*/>', "", xml, count=1)
    m = mujoco.MjModel.from_xml_string(xml)
    m.opt.timestep = sc["physics_dt"]
    only_soles_collide(m, sc["ground_friction"])
    drv = Drives(m, sc["drives"], "ours" if sc["motor_inertia_and_friction"] else "published")
    d = mujoco.MjData(m)
    pos, quat = sc["base_position"], sc["base_quat"]
    if sc["pinned"]:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
        m.body_pos[b] = pos
        m.body_quat[b] = quat
    else:
        d.qpos[0:3] = pos
        d.qpos[3:7] = quat
    for k in range(len(drv.drives)):
        d.qpos[drv.qadr[k]] = sc["q0"][k]
        d.qvel[drv.vadr[k]] = sc["dq0"][k]
    mujoco.mj_forward(m, d)
    sub = int(round(sc["tick_dt"] / sc["physics_dt"]))
    out = {"engine": "mujoco " + mujoco.__version__, "q": [], "tau": [], "base_position": [], "base_quat": []}
    step_ns, engine_ns = [], []
    clock = time.perf_counter_ns
    for c in map(command_arrays, sc["commands"]):
        for _ in range(sub):
            t0 = clock()
            drv.apply(d, c)
            t1 = clock()
            mujoco.mj_step(m, d)
            t2 = clock()
            step_ns.append(t2 - t0)
            engine_ns.append(t2 - t1)
        out["q"].append(drv.q(d))
        out["tau"].append(drv.tau.tolist())
        if sc["pinned"]:
            out["base_position"].append(list(map(float, pos)))
            out["base_quat"].append(list(map(float, quat)))
        else:
            out["base_position"].append([float(x) for x in d.qpos[0:3]])
            out["base_quat"].append([float(x) for x in d.qpos[3:7]])
    if step_ns:
        out["step_us"] = sorted(step_ns)[len(step_ns) // 2] / 1e3
        out["engine_step_us"] = sorted(engine_ns)[len(engine_ns) // 2] / 1e3
    return out


def set_options(m, text):
    """Sets fields of MuJoCo's mjOption from the JSON object `text`
    (BK_MUJOCO_OPT); a field MuJoCo does not have, or a value it cannot take,
    ends the plant with one line that names it."""
    try:
        options = json.loads(text)
    except ValueError as e:
        raise SystemExit("BK_MUJOCO_OPT: not JSON (%s): %s" % (e, text))
    if not isinstance(options, dict):
        raise SystemExit("BK_MUJOCO_OPT: expected a JSON object of mjOption fields, got %s" % text)
    for k, v in options.items():
        if not hasattr(m.opt, k):
            raise SystemExit("BK_MUJOCO_OPT: MuJoCo's mjOption has no field %r" % k)
        try:
            setattr(m.opt, k, v)
        except (TypeError, ValueError) as e:
            raise SystemExit("BK_MUJOCO_OPT: %s = %r: %s" % (k, v, e))


def rotation(quat):
    """The 3 × 3 rotation matrix of a unit quaternion (w, x, y, z)."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat, dtype=float))
    return rot.reshape(3, 3)


def world_angular_velocity(quat, local):
    """A free joint's angular velocity in the world frame: MuJoCo keeps a
    free joint's linear velocity in the world frame but its angular velocity
    in the body's own frame, so it is rotated by the body's orientation
    (w, x, y, z)."""
    return rotation(quat) @ np.asarray(local, dtype=float)


# --------------------------------------------------------------------- live

class G1:
    def __init__(self, c):
        xml = g1_xml(c["mjcf"], c)
        b = c["ball"]
        r, mass = b["radius"], b["mass"]
        i = b["inertia_factor"] * mass * r * r
        ball = ('<body name="ball" pos="3 0 %g"><freejoint name="ball_free"/>'
                '<inertial pos="0 0 0" mass="%g" diaginertia="%g %g %g"/>'
                '<geom name="ball" type="sphere" size="%g" friction="%g 0.005 0.0001" '
                'solref="%g %g"/></body>' % (r, mass, i, i, i, r, b["friction"], b["solref"][0], b["solref"][1]))
        xml = xml.replace("</worldbody>", ball + "</worldbody>", 1)
        xml = xml.replace("</mujoco>", '<equality><weld name="gantry" body1="pelvis"/></equality></mujoco>', 1)
        self.m = mujoco.MjModel.from_xml_string(xml)
        m = self.m
        m.opt.timestep = c["physics_dt"]
        set_options(m, os.environ.get("BK_MUJOCO_OPT", "{}"))
        self.sub = int(round(c["tick_dt"] / c["physics_dt"]))
        self.ball_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball")
        # The plant: ours (box soles alone collide, our motor terms and
        # envelope) unless `plant` says otherwise (the held-out set-ups).
        p = c.get("plant") or {}
        mu = p.get("friction", c["ground_friction"])
        if p.get("geometry", "soles") == "published":
            self.soles = published_contacts(m, mu, self.ball_geom)
        else:
            self.soles = only_soles_collide(m, mu, self.ball_geom)
        self.drv = Drives(m, c["drives"], p.get("joints", "ours"), p.get("envelope", True))
        self.drives = self.drv.drives
        self.qadr, self.vadr = self.drv.qadr, self.drv.vadr
        self.pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
        self.ball_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball")
        self.bq = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball_free")]
        self.bv = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball_free")]
        self.d = mujoco.MjData(m)
        d = self.d
        # The gantry weld (no relative pose given) holds the pelvis where qpos0
        # puts it: the initial base pose. Its relative pose was fixed at compile
        # time from the MJCF's qpos0 (the pelvis at its standing height, the feet
        # just off the ground), so it is computed again for the hoisted one
        # (mj_setConst also resets the state: the state is set after it).
        m.qpos0[0:3] = c["base_position"]
        m.qpos0[3:7] = c["base_quat"]
        mujoco.mj_setConst(m, d)
        d.qpos[0:3] = c["base_position"]
        d.qpos[3:7] = c["base_quat"]
        for k in range(len(self.drives)):
            d.qpos[self.qadr[k]] = c["q0"][k]
        mujoco.mj_forward(m, d)
        self.set_weld()
        self.cmd = {"q": list(c["q0"]), "dq": [0.0] * 23, "kp": [0.0] * 23, "kd": [0.0] * 23, "tau_ff": [0.0] * 23}
        self.first = None
        self.prev_v = np.zeros(3)
        self.t = 0.0

    def set_weld(self):
        # The weld holds the pelvis at qpos0's base pose, where `init` puts it.
        self.d.eq_active[0] = 1

    def step(self, c):
        self.cmd = c
        c = command_arrays(c)
        m, d = self.m, self.d
        for _ in range(self.sub):
            self.drv.apply(d, c)
            mujoco.mj_step(m, d)
            self.t += m.opt.timestep
            if self.first is None and d.ncon > 0:
                self.first_contact()
        return self.state()

    def first_contact(self):
        """Records the first sole to touch the ball: which, when, how fast."""
        m, d = self.m, self.d
        g1, g2 = d.contact.geom1, d.contact.geom2
        for a, b in zip(g1.tolist(), g2.tolist()):
            other = b if a == self.ball_geom else a if b == self.ball_geom else None
            if other in self.soles:
                foot = self.soles[other]
                fb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, foot + "_ankle_roll_link")
                v = np.zeros(6)
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, fb, v, 0)
                self.first = {"foot": foot, "t": self.t, "foot_velocity": list(map(float, v[3:6]))}
                return

    def release(self, c):
        m, d = self.m, self.d
        d.eq_active[0] = 0
        if "set_down" in c:
            return self.set_down(c["set_down"])
        d.qpos[0:3] = c["base_position"]
        d.qpos[3:7] = c["base_quat"]
        for k in range(len(self.drives)):
            d.qpos[self.qadr[k]] = c["q"][k]
        d.qvel[:] = 0.0
        d.qpos[self.bq:self.bq + 3] = c["ball"]
        d.qpos[self.bq + 3:self.bq + 7] = [1, 0, 0, 0]
        mujoco.mj_forward(m, d)
        return self.state()

    def set_down(self, s):
        """The robot put down by MuJoCo's own kinematics, at rest: joint
        angles s["q"]; s["support"] "both" (the base upright) or "left" (the
        base turned so the left sole is flat); the lowest foot geom s["drop_m"]
        above the floor; the ball at s["ball_from_pelvis"] (x, y) from the
        pelvis, on the floor."""
        m, d = self.m, self.d
        d.qvel[:] = 0.0
        d.qpos[0:3] = [0.0, 0.0, 1.0]
        d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
        for k in range(len(self.drives)):
            d.qpos[self.qadr[k]] = s["q"][k]
        d.qpos[self.bq:self.bq + 3] = [3.0, 0.0, 1.0]
        d.qpos[self.bq + 3:self.bq + 7] = [1, 0, 0, 0]
        mujoco.mj_forward(m, d)
        if s["support"] == "left":
            foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "left_ankle_roll_link")
            up = d.xmat[foot].reshape(3, 3)[:, 2]
            d.qpos[3:7] = quat_between(up, np.array([0.0, 0.0, 1.0]))
            mujoco.mj_forward(m, d)
        elif s["support"] != "both":
            raise SystemExit("set_down: support must be both or left, got %r" % s["support"])
        d.qpos[2] += s["drop_m"] - lowest_point(m, d, list(self.soles))
        mujoco.mj_forward(m, d)
        bx, by = s["ball_from_pelvis"]
        r = m.geom_size[self.ball_geom][0]
        d.qpos[self.bq:self.bq + 3] = [d.qpos[0] + bx, d.qpos[1] + by, r]
        mujoco.mj_forward(m, d)
        return self.state()

    def state(self):
        """The state after the last request as STATE_LEN little-endian f64:
        t, q[23], dq[23], tau[23], base position[3], base quaternion (w, x,
        y, z)[4], base velocity[3], gyro[3] (pelvis frame), accelerometer[3]
        (specific force, pelvis frame), ball position[3], velocity[3],
        spin[3] (world frame), first contact: foot (0 none, 1 left, 2 right), its time and
        the foot's velocity[3]."""
        m, d = self.m, self.d
        quat = d.qpos[3:7]
        rot = rotation(quat)
        v = d.qvel[0:3].copy()
        acc = (v - self.prev_v) / (m.opt.timestep * self.sub)
        self.prev_v = v
        spec = rot.T @ (acc + np.array([0, 0, 9.81]))
        first = self.first
        spin = world_angular_velocity(d.qpos[self.bq + 3:self.bq + 7], d.qvel[self.bv + 3:self.bv + 6])
        contact = ([0.0, 0.0, 0.0, 0.0, 0.0] if first is None else
                   [1.0 if first["foot"] == "left" else 2.0, first["t"]] + first["foot_velocity"])
        out = np.concatenate((
            [self.t], d.qpos[self.qadr], d.qvel[self.vadr], self.drv.tau,
            d.qpos[0:3], quat, v, d.qvel[3:6], spec,
            d.qpos[self.bq:self.bq + 3], d.qvel[self.bv:self.bv + 3], spin,
            contact)).astype("<f8")
        assert out.size == STATE_LEN
        return out.tobytes()


STATE_LEN = 100
STEP_LEN = 5 * 23


def live():
    """Requests on stdin: a JSON line ({"init": …}, {"release": …}, {"quit":
    {}}), or the line `step` followed by STEP_LEN little-endian f64 (q, dq,
    kp, kd, tau_ff, 23 each). Each request but quit is answered on stdout
    with the state (`G1.state`), binary: no text to format or parse in the
    5 ms tick."""
    g1 = None
    inp, out = sys.stdin.buffer, sys.stdout.buffer
    while True:
        line = inp.readline()
        if not line:
            break
        if line == b"step\n":
            raw = inp.read(STEP_LEN * 8)
            if len(raw) != STEP_LEN * 8:
                raise SystemExit("step: %d of %d bytes" % (len(raw), STEP_LEN * 8))
            a = np.frombuffer(raw, dtype="<f8").reshape(5, 23)
            reply = g1.step({"q": a[0], "dq": a[1], "kp": a[2], "kd": a[3], "tau_ff": a[4]})
        else:
            req = json.loads(line)
            if "quit" in req:
                break
            if "init" in req:
                g1 = G1(req["init"])
                reply = g1.state()
            elif "release" in req:
                reply = g1.release(req["release"])
            else:
                raise SystemExit("unknown request %s" % list(req))
        out.write(reply)
        out.flush()


def main():
    if len(sys.argv) >= 2 and sys.argv[1] == "live":
        live()
    elif len(sys.argv) == 5 and sys.argv[1] == "scenario":
        mjcf, sc_path, out_path = sys.argv[2:5]
        with open(sc_path) as f:
            scenarios = json.load(f)
        with open(out_path, "w") as f:
            json.dump([play(mjcf, sc) for sc in scenarios], f)
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main()
