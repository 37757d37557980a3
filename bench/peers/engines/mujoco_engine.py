"""MuJoCo, the object and the gripper compiled from their URDFs into one
model (MjSpec.attach), position actuators on the gripper's joints, depth
from the offscreen renderer on OSMesa (Mesa's llvmpipe, from Debian)."""

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from . import (  # noqa: E402
    BASE_JOINTS,
    BASE_KP,
    BASE_KV,
    FINGERS,
    HIDDEN_PALM,
    dof_order,
    inf_beyond,
    to_fractions,
)

THREADS = (
    "mj_step runs on the calling thread (no thread pool is made); OSMesa's "
    "llvmpipe with LP_NUM_THREADS=1; the process is pinned to one CPU"
)

# Contact filter as in ours: the gripper touches the object, nothing
# touches itself.
GRIPPER_BITS = (2, 1)
OBJECT_BITS = (1, 2)


def version():
    return f"mujoco {mujoco.__version__}"


class Engine:
    def __init__(self, work, obj, work_dir):
        ep = work["episode"]
        self.ep = ep
        self.obj = obj
        top = mujoco.MjSpec()
        top.option.timestep = ep["dt_s"]
        top.option.gravity = [0, 0, -9.81 if ep["gravity"] else 0]
        top.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        pose = obj["world_from_urdf"]
        x, y, z, w = pose["quat_xyzw"]
        obj_spec = mujoco.MjSpec.from_file(os.path.join(work_dir, obj["urdf"]))
        grip_spec = mujoco.MjSpec.from_file(os.path.join(work_dir, work["gripper_urdf"]))
        obj_spec.compiler.discardvisual = True
        grip_spec.compiler.discardvisual = True
        for g in obj_spec.geoms:
            g.friction[0] = ep["object_friction"]
            g.contype, g.conaffinity = OBJECT_BITS
        for g in grip_spec.geoms:
            g.friction[0] = ep["finger_friction"]
            g.contype, g.conaffinity = GRIPPER_BITS
        frame = top.worldbody.add_frame(pos=pose["xyz"], quat=[w, x, y, z])
        top.attach(obj_spec, prefix="obj_", frame=frame)
        top.attach(grip_spec, prefix="grip_", frame=top.worldbody.add_frame())
        for name, kp, kv in zip(BASE_JOINTS, BASE_KP, BASE_KV):
            a = top.add_actuator(name=name, target="grip_" + name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_position(kp=kp, kv=kv)
        kp, kv = ep["finger_gains"]
        for name in FINGERS:
            a = top.add_actuator(name=name, target="grip_" + name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_position(kp=kp, kv=kv)
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.forcerange = [-ep["finger_force_n"], ep["finger_force_n"]]
        for cam in obj["cameras"]:
            q = cam["world_from_camera"]["quat_xyzw"]
            top.worldbody.add_camera(
                name=f"view{cam['side']}",
                pos=cam["world_from_camera"]["xyz"],
                quat=[q[3], q[0], q[1], q[2]],
                fovy=cam["fov_y_deg"],
            )
        top.visual.quality.offsamples = 0
        self.model = m = top.compile()
        # MuJoCo's clipping planes are in units of the model's extent.
        near, far = obj["cameras"][0]["near_far_m"]
        m.vis.map.znear = near / m.stat.extent
        m.vis.map.zfar = far / m.stat.extent
        self.data = mujoco.MjData(m)
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or "" for j in range(m.njnt)]
        obj_names = [n[len("obj_"):] if n.startswith("obj_") else "" for n in names]
        self.dof_qpos = [m.jnt_qposadr[j] for j in dof_order(obj, obj_names)]
        self.dof_qvel = [m.jnt_dofadr[j] for j in dof_order(obj, obj_names)]
        self.base_qpos = [m.jnt_qposadr[jid("grip_" + n)] for n in BASE_JOINTS]
        self.finger_qpos = [m.jnt_qposadr[jid("grip_" + n)] for n in FINGERS]
        self.base_act = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in BASE_JOINTS]
        self.finger_act = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in FINGERS]
        body_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in range(m.nbody)]
        self.gripper_geom = np.array([body_names[b].startswith("grip_") for b in m.geom_bodyid])
        self.renderers = {}

    def reset(self, positions, palm_xyz, roll_pitch_yaw):
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        for a, q in zip(self.dof_qpos, positions):
            d.qpos[a] = q
        palm = list(palm_xyz) if palm_xyz is not None else list(HIDDEN_PALM)
        rpy = list(roll_pitch_yaw) if roll_pitch_yaw is not None else [0.0, 0.0, 0.0]
        for a, act, q in zip(self.base_qpos, self.base_act, palm + rpy):
            d.qpos[a] = q
            d.ctrl[act] = q
        for a, act in zip(self.finger_qpos, self.finger_act):
            d.qpos[a] = self.ep["finger_stroke_m"]
            d.ctrl[act] = self.ep["finger_stroke_m"]
        mujoco.mj_forward(m, d)

    def drive_palm(self, xyz):
        for act, q in zip(self.base_act[:3], xyz):
            self.data.ctrl[act] = q

    def set_finger_target(self, stroke):
        for act in self.finger_act:
            self.data.ctrl[act] = stroke

    def step(self):
        mujoco.mj_step(self.model, self.data)

    def gripper_in_contact(self):
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            if c.dist <= 0 and self.gripper_geom[c.geom1] != self.gripper_geom[c.geom2]:
                return True
        return False

    def fractions(self):
        return to_fractions(self.obj, [float(self.data.qpos[a]) for a in self.dof_qpos])

    def hide_gripper(self):
        for a, q in zip(self.base_qpos, list(HIDDEN_PALM) + [0.0, 0.0, 0.0]):
            self.data.qpos[a] = q
        mujoco.mj_forward(self.model, self.data)

    def depth(self, cam):
        side = cam["side"]
        r = self.renderers.get(side)
        if r is None:
            r = mujoco.Renderer(self.model, side, side)
            r.enable_depth_rendering()
            self.renderers[side] = r
        r.update_scene(self.data, camera=f"view{side}")
        return inf_beyond(np.array(r.render()), cam["near_far_m"][1])

    def close(self):
        for r in self.renderers.values():
            r.close()
        self.renderers.clear()
