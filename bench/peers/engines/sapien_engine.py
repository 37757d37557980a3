"""SAPIEN 3 (PhysX 5 articulations on the CPU). Its renderer needs a Vulkan
device; where none is usable (Mesa's lavapipe lacks a feature it asks for)
the physics runs without one and `depth` says why."""

import os
import xml.etree.ElementTree as ET

import numpy as np
import sapien

from . import BASE_JOINTS, BASE_KP, BASE_KV, FINGERS, HIDDEN_PALM, dof_order, to_fractions

THREADS = (
    "PhysxCpuSystem steps on the calling thread; the process is pinned to "
    "one CPU"
)

BASE_FORCE = 1.0e4
# PhysX's filter, as in ours: the gripper touches the object, nothing
# touches itself ((a0 & b1) or (b0 & a1)).
GRIPPER_GROUPS = [2, 1, 0, 0]
OBJECT_GROUPS = [1, 2, 0, 0]


def version():
    return f"sapien {sapien.__version__}"


def render_system():
    """SAPIEN's renderer, or why there is none. When it finds no device by
    itself, it is offered the first Vulkan device (lavapipe here) by name,
    and that error is the one reported."""
    try:
        return sapien.render.RenderSystem(), None
    except Exception as e:
        first = f"{type(e).__name__}: {e}"
    try:
        return sapien.render.RenderSystem("pci:0"), None
    except Exception as e:
        return None, f"{first}; asked for the first Vulkan device (pci:0): {e}"


def without_visuals(path):
    """A copy of a URDF with its <visual> elements dropped: SAPIEN's loader
    makes render materials for visuals, which needs a rendering device."""
    tree = ET.parse(path)
    for link in tree.getroot().iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
    out = path[: -len(".urdf")] + ".collision.urdf"
    tree.write(out)
    return out


class Engine:
    def __init__(self, work, obj, work_dir):
        ep = work["episode"]
        self.ep = ep
        self.obj = obj
        sapien.physx.set_scene_config(gravity=[0, 0, -9.81 if ep["gravity"] else 0])
        systems = [sapien.physx.PhysxCpuSystem()]
        self.renderer, self.render_error = render_system()
        if self.renderer is not None:
            systems.append(self.renderer)
        self.scene = sapien.Scene(systems)
        self.scene.set_timestep(ep["dt_s"])
        loader = self.scene.create_urdf_loader()
        loader.fix_root_link = True
        pose = obj["world_from_urdf"]
        x, y, z, w = pose["quat_xyzw"]
        urdfs = [os.path.join(work_dir, obj["urdf"]), os.path.join(work_dir, work["gripper_urdf"])]
        if self.renderer is None:
            urdfs = [without_visuals(u) for u in urdfs]
        self.body = loader.load(urdfs[0])
        self.body.set_root_pose(sapien.Pose(pose["xyz"], [w, x, y, z]))
        self.gripper = loader.load(urdfs[1])
        self.gripper.set_root_pose(sapien.Pose())
        object_material = sapien.physx.PhysxMaterial(ep["object_friction"], ep["object_friction"], 0)
        finger_material = sapien.physx.PhysxMaterial(ep["finger_friction"], ep["finger_friction"], 0)
        self.gripper_links = set()
        for art, material, groups in (
            (self.body, object_material, OBJECT_GROUPS),
            (self.gripper, finger_material, GRIPPER_GROUPS),
        ):
            for link in art.links:
                for shape in link.collision_shapes:
                    shape.physical_material = material
                    shape.set_collision_groups(groups)
        self.gripper_links = {link.entity for link in self.gripper.links}
        names = [j.name for j in self.body.active_joints]
        self.dofs = dof_order(obj, names)
        gjoints = {j.name: j for j in self.gripper.active_joints}
        gnames = [j.name for j in self.gripper.active_joints]
        self.base = [gnames.index(n) for n in BASE_JOINTS]
        self.fingers = [gnames.index(n) for n in FINGERS]
        for n, k, c in zip(BASE_JOINTS, BASE_KP, BASE_KV):
            gjoints[n].set_drive_property(k, c, BASE_FORCE, "force")
        fk, fc = ep["finger_gains"]
        for n in FINGERS:
            gjoints[n].set_drive_property(fk, fc, ep["finger_force_n"], "force")
        self.gjoints = [gjoints[n] for n in gnames]
        self.camera = None

    def reset(self, positions, palm_xyz, roll_pitch_yaw):
        q = np.zeros(len(self.body.active_joints))
        for i, v in zip(self.dofs, positions):
            q[i] = v
        self.body.set_qpos(q)
        self.body.set_qvel(np.zeros_like(q))
        palm = list(palm_xyz) if palm_xyz is not None else list(HIDDEN_PALM)
        rpy = list(roll_pitch_yaw) if roll_pitch_yaw is not None else [0.0, 0.0, 0.0]
        g = np.zeros(len(self.gjoints))
        for i, v in zip(self.base, palm + rpy):
            g[i] = v
        for i in self.fingers:
            g[i] = self.ep["finger_stroke_m"]
        self.gripper.set_qpos(g)
        self.gripper.set_qvel(np.zeros_like(g))
        for j, v in zip(self.gjoints, g):
            j.set_drive_target(float(v))

    def drive_palm(self, xyz):
        for i, v in zip(self.base[:3], xyz):
            self.gjoints[i].set_drive_target(float(v))

    def set_finger_target(self, stroke):
        for i in self.fingers:
            self.gjoints[i].set_drive_target(stroke)

    def step(self):
        self.scene.step()

    def gripper_in_contact(self):
        for c in self.scene.get_contacts():
            a, b = (body.entity in self.gripper_links for body in c.bodies)
            if a != b and any(pt.separation <= 0 for pt in c.points):
                return True
        return False

    def fractions(self):
        q = self.body.get_qpos()
        return to_fractions(self.obj, [float(q[i]) for i in self.dofs])

    def hide_gripper(self):
        g = self.gripper.get_qpos()
        for i, v in zip(self.base, list(HIDDEN_PALM) + [0.0, 0.0, 0.0]):
            g[i] = v
        self.gripper.set_qpos(g)

    def depth(self, cam):
        if self.renderer is None:
            raise RuntimeError(f"no Vulkan device SAPIEN can use ({self.render_error})")
        side = cam["side"]
        if self.camera is None or self.camera.width != side:
            mount = sapien.Entity()
            self.camera = sapien.render.RenderCameraComponent(side, side)
            self.camera.set_fovy(np.deg2rad(cam["fov_y_deg"]))
            self.camera.near, self.camera.far = cam["near_far_m"]
            mount.add_component(self.camera)
            self.scene.add_entity(mount)
            q = cam["world_from_camera"]["quat_xyzw"]
            # SAPIEN's camera looks along +x with z up; ours along -z, y up.
            gl = sapien.Pose(cam["world_from_camera"]["xyz"], [q[3], q[0], q[1], q[2]])
            mount.set_pose(gl * sapien.Pose([0, 0, 0], [0.5, 0.5, -0.5, -0.5]))
        self.scene.update_render()
        self.camera.take_picture()
        position = self.camera.get_picture("Position")
        depth = -position[..., 2]
        depth[position[..., 3] >= 1] = np.inf
        return depth

    def close(self):
        self.scene = None
