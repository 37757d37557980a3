"""The peer engines. Each module offers:

- `version()`: the engine's version string;
- `THREADS`: how its thread count is held at one;
- `Engine(work, obj, work_dir)`: the object of `obj` and the gripper in one
  world, with `reset(positions, palm_xyz, roll_pitch_yaw)` (palm None: the
  gripper out of sight), `drive_palm(xyz)`, `set_finger_target(stroke)`,
  `step()`, `gripper_in_contact()`, `fractions()`, `depth(camera)` (z-depth
  in metres, inf where nothing is hit), `hide_gripper()` and `close()`.
"""

import importlib

NAMES = ("pybullet", "mujoco", "sapien")

# The gripper URDF's joints (actaim_sim::gripper::gripper_urdf): the palm's
# six base joints, then the fingers.
BASE_JOINTS = ("base_x", "base_y", "base_z", "base_roll", "base_pitch", "base_yaw")
FINGERS = ("finger_left", "finger_right")
# Stiff position servos (kp, kd per base joint) stand in for our kinematic
# palm in the engines whose drives take gains in SI units.
BASE_KP = (2.0e4, 2.0e4, 2.0e4, 2.0e3, 2.0e3, 2.0e3)
BASE_KV = (4.0e2, 4.0e2, 4.0e2, 4.0e1, 4.0e1, 4.0e1)

# Where the gripper waits when it must be out of the picture: above every
# camera's view (the views look down at the object from the front).
HIDDEN_PALM = (0.0, 0.0, 6.5)


def load(name):
    return importlib.import_module(f"engines.{name}_engine")


def dof_order(obj, names):
    """Indices into `names` of the object's DoFs, in work.json's order."""
    index = {n: i for i, n in enumerate(names)}
    missing = [d["joint"] for d in obj["dofs"] if d["joint"] not in index]
    if missing:
        raise RuntimeError(f"{obj['name']}: joints {missing} not found among {names}")
    return [index[d["joint"]] for d in obj["dofs"]]


def to_fractions(obj, positions):
    return [(q - d["lower"]) / (d["upper"] - d["lower"]) for q, d in zip(positions, obj["dofs"])]


def inf_beyond(depth, far):
    """Background (at or past the far plane) as inf, like our renderer."""
    depth = depth.astype("float32")
    depth[depth >= 0.999 * far] = float("inf")
    return depth
