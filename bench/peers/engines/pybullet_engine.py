"""PyBullet (Bullet 3 multibodies), DIRECT mode, TinyRenderer for depth."""

import os

import numpy as np
import pybullet as p

from . import BASE_JOINTS, FINGERS, HIDDEN_PALM, dof_order, inf_beyond, to_fractions

THREADS = (
    "DIRECT mode: Bullet steps on the calling thread and TinyRenderer "
    "rasterises on it; the process is pinned to one CPU"
)

# The base joints stand in for our kinematic palm: a stiff position motor
# with a force far above anything the object can push back with.
BASE_FORCE = 1.0e4


def version():
    from importlib.metadata import version as installed

    return f"pybullet {installed('pybullet')} (API {p.getAPIVersion()})"


def joint_names(client, body):
    return [
        p.getJointInfo(body, j, physicsClientId=client)[1].decode()
        for j in range(p.getNumJoints(body, physicsClientId=client))
    ]


class Engine:
    def __init__(self, work, obj, work_dir):
        ep = work["episode"]
        self.ep = ep
        self.obj = obj
        c = self.client = p.connect(p.DIRECT)
        p.setTimeStep(ep["dt_s"], physicsClientId=c)
        p.setGravity(0, 0, -9.81 if ep["gravity"] else 0, physicsClientId=c)
        # Without it the broadphase's pair order follows the history of
        # overlaps, and an outcome what ran before it.
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
        pose = obj["world_from_urdf"]
        flags = p.URDF_USE_INERTIA_FROM_FILE
        self.body = p.loadURDF(
            os.path.join(work_dir, obj["urdf"]),
            basePosition=pose["xyz"],
            baseOrientation=pose["quat_xyzw"],
            useFixedBase=True,
            flags=flags,
            physicsClientId=c,
        )
        self.gripper = p.loadURDF(
            os.path.join(work_dir, work["gripper_urdf"]),
            useFixedBase=True,
            flags=flags,
            physicsClientId=c,
        )
        names = joint_names(c, self.body)
        self.dofs = dof_order(obj, names)
        # Bullet applies <dynamics damping>, not friction: joint friction is
        # the usual zero-velocity motor capped at the friction force; every
        # other motor of the object is off.
        for j in range(len(names)):
            friction = p.getJointInfo(self.body, j, physicsClientId=c)[7]
            p.setJointMotorControl2(
                self.body, j, p.VELOCITY_CONTROL, targetVelocity=0, force=friction, physicsClientId=c
            )
        for link in range(-1, len(names)):
            p.changeDynamics(self.body, link, lateralFriction=ep["object_friction"], physicsClientId=c)
        gnames = joint_names(c, self.gripper)
        self.base = [gnames.index(n) for n in BASE_JOINTS]
        self.fingers = [gnames.index(n) for n in FINGERS]
        for link in range(-1, len(gnames)):
            p.changeDynamics(self.gripper, link, lateralFriction=ep["finger_friction"], physicsClientId=c)
        self.palm_target = list(HIDDEN_PALM)
        self.rpy = [0.0, 0.0, 0.0]
        self.finger_target = ep["finger_stroke_m"]
        # resetJointState keeps Bullet's contact caches (and warm starts)
        # from the episode before, so that an outcome would depend on what
        # ran earlier; a saved state restores those too.
        self.fresh = p.saveState(physicsClientId=c)

    def reset(self, positions, palm_xyz, roll_pitch_yaw):
        c = self.client
        p.restoreState(stateId=self.fresh, physicsClientId=c)
        for j, q in zip(self.dofs, positions):
            p.resetJointState(self.body, j, q, 0.0, physicsClientId=c)
        self.palm_target = list(palm_xyz) if palm_xyz is not None else list(HIDDEN_PALM)
        self.rpy = list(roll_pitch_yaw) if roll_pitch_yaw is not None else [0.0, 0.0, 0.0]
        for j, q in zip(self.base, self.palm_target + self.rpy):
            p.resetJointState(self.gripper, j, q, 0.0, physicsClientId=c)
        self.finger_target = self.ep["finger_stroke_m"]
        for j in self.fingers:
            p.resetJointState(self.gripper, j, self.finger_target, 0.0, physicsClientId=c)
        self._apply_motors()

    def _apply_motors(self):
        c = self.client
        p.setJointMotorControlArray(
            self.gripper,
            self.base,
            p.POSITION_CONTROL,
            targetPositions=self.palm_target + self.rpy,
            forces=[BASE_FORCE] * 6,
            positionGains=[1.0] * 6,
            velocityGains=[1.0] * 6,
            physicsClientId=c,
        )
        p.setJointMotorControlArray(
            self.gripper,
            self.fingers,
            p.POSITION_CONTROL,
            targetPositions=[self.finger_target] * 2,
            forces=[self.ep["finger_force_n"]] * 2,
            physicsClientId=c,
        )

    def drive_palm(self, xyz):
        self.palm_target = [float(x) for x in xyz]
        self._apply_motors()

    def set_finger_target(self, stroke):
        self.finger_target = stroke
        self._apply_motors()

    def step(self):
        p.stepSimulation(physicsClientId=self.client)

    def gripper_in_contact(self):
        # Bullet keeps manifold points up to its contact breaking threshold
        # apart; a touch is a distance of zero or less.
        points = p.getContactPoints(self.gripper, self.body, physicsClientId=self.client)
        return any(c[8] <= 0.0 for c in points)

    def fractions(self):
        states = p.getJointStates(self.body, self.dofs, physicsClientId=self.client)
        return to_fractions(self.obj, [s[0] for s in states])

    def hide_gripper(self):
        for j, q in zip(self.base, list(HIDDEN_PALM) + [0.0, 0.0, 0.0]):
            p.resetJointState(self.gripper, j, q, 0.0, physicsClientId=self.client)

    def depth(self, cam):
        near, far = cam["near_far_m"]
        side = cam["side"]
        view = p.computeViewMatrix(cam["eye"], cam["target"], cam["up"], physicsClientId=self.client)
        proj = p.computeProjectionMatrixFOV(cam["fov_y_deg"], 1.0, near, far, physicsClientId=self.client)
        _, _, _, buf, _ = p.getCameraImage(
            side,
            side,
            view,
            proj,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        d = np.asarray(buf, dtype=np.float64).reshape(side, side)
        # The OpenGL depth buffer back to z-depth in metres.
        z = far * near / (far - (far - near) * d)
        return inf_beyond(z, far)

    def close(self):
        p.disconnect(physicsClientId=self.client)
