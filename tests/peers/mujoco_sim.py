#!/usr/bin/env python3
"""MuJoCo peer of `lure bench sim`: the same URDF, gains, dt and scripted pattern, on one core.

Loads assets/robots/go2/go2.urdf into MuJoCo (MjSpec), adds the free joint, a ground plane and position
actuators with the robot config's PD gains and armature and the URDF's effort limits, replaces cylinders by capsules
(as lure's robot config does), then runs `--robots` copies of the stand-then-trot pattern of
src/sim/pattern.rs for `--seconds` each, targets updated every 4 steps (50 Hz), and prints JSON with
robot_steps_per_sec. Usage: pip install mujoco; python3 tests/peers/mujoco_sim.py --robots 16
"""
import argparse
import json
import math
import os
import time

import mujoco

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
LEGS = ["FL", "FR", "RL", "RR"]
LEG_PHASE = [0.0, 0.5, 0.5, 0.0]
JOINTS = [f"{l}_{j}_joint" for l in LEGS for j in ["hip", "thigh", "calf"]]
DEFAULT_Q = [0.0, 0.9, -1.8] * 4


def build(urdf, kp, kd, dt, armature):
    spec = mujoco.MjSpec.from_file(urdf)
    spec.option.timestep = dt
    base = spec.worldbody.first_body()
    base.add_freejoint()
    for j in spec.joints:
        if j.name in JOINTS:
            j.armature = armature
    for g in spec.geoms:
        if g.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
            g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        g.contype, g.conaffinity = 1, 0  # robot touches the ground only
    floor = spec.worldbody.add_geom()
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [100, 100, 0.1]
    floor.contype, floor.conaffinity = 0, 1
    model0 = spec.compile()
    for name in JOINTS:
        jid = mujoco.mj_name2id(model0, mujoco.mjtObj.mjOBJ_JOINT, name)
        a = spec.add_actuator()
        a.name = name
        a.target = name
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=kp, kv=kd)
        effort = float(model0.jnt_actfrcrange[jid][1]) if model0.jnt_actfrclimited[jid] else 0.0
        if effort <= 0:
            effort = {"hip": 23.7, "thigh": 23.7, "calf": 45.43}[name.split("_")[1]]
        a.forcelimited = True
        a.forcerange = [-effort, effort]
    return spec.compile()


def targets(t, stand_s, freq, thigh_amp, calf_amp):
    q = list(DEFAULT_Q)
    if t < stand_s:
        return q
    t -= stand_s
    ramp = min(t * freq, 1.0)
    for leg, ph in enumerate(LEG_PHASE):
        a = 2 * math.pi * (freq * t + ph)
        q[leg * 3 + 1] += ramp * thigh_amp * math.sin(a)
        q[leg * 3 + 2] -= ramp * calf_amp * max(math.cos(a), 0.0)
    return q


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--urdf", default=os.path.join(ROOT, "assets/robots/go2/go2.urdf"))
    p.add_argument("--robots", type=int, default=1)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--dt", type=float, default=0.005)
    p.add_argument("--kp", type=float, default=40.0)
    p.add_argument("--kd", type=float, default=1.0)
    p.add_argument("--armature", type=float, default=0.01)
    p.add_argument("--height", type=float, default=0.29)
    # The pattern of configs/sim.toml [pattern].
    p.add_argument("--stand-s", type=float, default=1.0)
    p.add_argument("--freq-hz", type=float, default=2.0)
    p.add_argument("--thigh-amp", type=float, default=0.25)
    p.add_argument("--calf-amp", type=float, default=0.4)
    a = p.parse_args()

    model = build(a.urdf, a.kp, a.kd, a.dt, a.armature)
    qadr = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in JOINTS]
    datas = []
    for _ in range(a.robots):
        d = mujoco.MjData(model)
        d.qpos[0:3] = [0, 0, a.height]
        d.qpos[3:7] = [1, 0, 0, 0]
        for adr, q in zip(qadr, DEFAULT_Q):
            d.qpos[adr] = q
        d.ctrl[:] = DEFAULT_Q
        mujoco.mj_forward(model, d)
        datas.append(d)
    steps = int(round(a.seconds / a.dt))
    t0 = time.perf_counter()
    for d in datas:
        for k in range(0, steps, 4):
            d.ctrl[:] = targets(k * a.dt, a.stand_s, a.freq_hz, a.thigh_amp, a.calf_amp)
            mujoco.mj_step(model, d, nstep=min(4, steps - k))
    wall = time.perf_counter() - t0
    rate = steps * a.robots / wall
    print(json.dumps({
        "simulator": f"mujoco {mujoco.__version__}",
        "robot_steps_per_sec": rate,
        "realtime_factor": rate * a.dt,
        "robots": a.robots,
        "threads": 1,
        "dt_s": a.dt,
        "seconds": a.seconds,
        "wall_s": wall,
        "mean_final_base_height_m": sum(d.qpos[2] for d in datas) / len(datas),
    }, indent=2))


if __name__ == "__main__":
    main()
