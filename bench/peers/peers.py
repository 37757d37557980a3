"""Runs the work of `actaim bench peers` in one peer simulator and writes
what it measured as JSON.

    peers.py --work DIR/work.json --engine pybullet|mujoco|sapien \
             --seconds S --out OUT.json [--render-cases OBJ:CASE,...]

Everything the episode needs (step counts, distances, forces, frictions,
the actions, the cameras) comes from work.json, which `actaim bench peers`
writes from the Rust code's own constants: this script holds none of its
own. The episode is the one in sim/src/episode.rs, step for step:

    reset -> approach along the gripper's +z (smoothstep, stopped at the
    first contact) -> close (finger motors to 0 under the force cap) ->
    move 0.25 m along F (smoothstep) -> settle.

Each engine runs in its own process, which `actaim bench peers` pins to one
CPU (taskset); the thread settings of each engine are set here too and
reported in the output ("threads").

A failure to import, load or run is written to OUT.json as the engine's
error, and the script exits 0, so that the caller reports it as such.
"""

import argparse
import json
import math
import os
import sys
import time
import traceback

# Before any engine is imported: one thread for OpenMP / BLAS and for
# Mesa's software rasterisers (llvmpipe under OSMesa, lavapipe).
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "LP_NUM_THREADS"):
    os.environ.setdefault(var, "1")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

import engines  # noqa: E402


def smoothstep(t):
    t = min(max(t, 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def quat_to_matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def run_episode(eng, ep, action, positions, replay_steps=None):
    """One episode, as sim/src/episode.rs runs it; returns the outcome.

    With `replay_steps`, the approach runs exactly that many steps (ours'
    count for the action) whatever the engine reports: the same commanded
    palm trajectory as ours. Without, it stops at the engine's first
    reported touch, as ours stops at its first contact."""
    v = action["vector"]
    rot = quat_to_matrix(v[0:4])
    point = np.array(v[4:7], dtype=float)
    direction = np.array(v[7:10], dtype=float)
    approach = rot[:, 2]
    offset = ep["fingertip_offset_m"]

    def palm(tcp):
        return tcp - approach * offset

    start_tcp = point - approach * ep["standoff_m"]
    eng.reset(positions, *start_pose(ep, action))
    before = eng.fractions()
    tcp = start_tcp
    contact = False
    n = ep["approach_steps"]
    taken = 0
    for i in range(1, n + 1):
        tcp = start_tcp + approach * (ep["standoff_m"] * smoothstep(i / n))
        eng.drive_palm(palm(tcp))
        eng.step()
        taken = i
        if replay_steps is None:
            if eng.gripper_in_contact():
                contact = True
                break
        elif i >= replay_steps:
            contact = replay_steps < n
            break
    eng.set_finger_target(0.0)
    for _ in range(ep["close_steps"]):
        eng.drive_palm(palm(tcp))
        eng.step()
    n = ep["move_steps"]
    for i in range(1, n + 1):
        target = tcp + direction * (ep["move_distance_m"] * smoothstep(i / n))
        eng.drive_palm(palm(target))
        eng.step()
    end = palm(tcp + direction * ep["move_distance_m"])
    for _ in range(ep["settle_steps"]):
        eng.drive_palm(end)
        eng.step()
    return {
        "fractions_before": [float(f) for f in before],
        "fractions_after": [float(f) for f in eng.fractions()],
        "contact_on_approach": contact,
        "approach_steps_taken": taken,
    }


def start_pose(ep, action):
    """The palm's start position and base angles of `action`."""
    v = action["vector"]
    approach = quat_to_matrix(v[0:4])[:, 2]
    start_tcp = np.array(v[4:7], dtype=float) - approach * ep["standoff_m"]
    return start_tcp - approach * ep["fingertip_offset_m"], action["roll_pitch_yaw"]


def steps(eng, n):
    """`n` physics steps, the palm held where it is."""
    for _ in range(n):
        eng.step()


def rate(seconds, f):
    """Calls f until `seconds` are spent (at least 3 times): calls/s."""
    f()
    start = time.perf_counter()
    n = 0
    while n < 3 or time.perf_counter() - start < seconds:
        f()
        n += 1
    return n / (time.perf_counter() - start)


def measure(engine_name, work, work_dir, seconds, render_cases, dump_dir):
    ep = work["episode"]
    out = {"engine": engine_name, "objects": []}
    module = engines.load(engine_name)
    out["version"] = module.version()
    out["threads"] = module.THREADS
    for k, obj in enumerate(work["objects"]):
        eng = module.Engine(work, obj, work_dir)
        row = {"name": obj["name"]}
        row["scripted"] = run_episode(eng, ep, obj["scripted"], obj["initial_positions"])
        row["episodes_per_s"] = rate(
            seconds,
            lambda: run_episode(eng, ep, obj["scripted"], obj["initial_positions"]),
        )
        row["resets_per_s"] = rate(seconds, lambda: eng.reset(obj["initial_positions"], *start_pose(ep, obj["scripted"])))
        row["steps_per_s"] = 100 * rate(seconds, lambda: steps(eng, 100))
        start = time.perf_counter()
        row["random"] = [
            run_episode(eng, ep, case["action"], case["initial_positions"]) for case in obj["random"]
        ]
        row["random_per_s"] = len(obj["random"]) / max(time.perf_counter() - start, 1e-9)
        row["random_replayed"] = [
            run_episode(
                eng, ep, case["action"], case["initial_positions"], case["ours"]["approach_steps_taken"]
            )
            for case in obj["random"]
        ]
        row["scripted_replayed"] = run_episode(
            eng,
            ep,
            obj["scripted"],
            obj["initial_positions"],
            obj["scripted_ours"]["approach_steps_taken"],
        )
        if k == 0:
            out["depth"] = depth_rates(eng, obj, seconds, dump_dir, engine_name)
        for case_index in render_cases.get(k, []):
            dump_case(eng, ep, obj, k, case_index, dump_dir, engine_name)
        out["objects"].append(row)
        eng.close()
    return out


def depth_rates(eng, obj, seconds, dump_dir, engine_name):
    """Depth images/s of the closed object per camera, or why not; the
    128x128 image is written as raw float32 for the comparison with ours."""
    rows = []
    eng.reset(obj["initial_positions"], None, None)
    for cam in obj["cameras"]:
        row = {"side": cam["side"]}
        try:
            image = np.asarray(eng.depth(cam), dtype="<f4")
            if cam["side"] == 128:
                image.tofile(os.path.join(dump_dir, f"{engine_name}-closed.f32"))
            row["images_per_s"] = rate(seconds, lambda: eng.depth(cam))
        except Exception as e:  # reported, not hidden
            row["error"] = f"{type(e).__name__}: {e}"
        rows.append(row)
    return rows


def dump_case(eng, ep, obj, k, case_index, dump_dir, engine_name):
    """The depth (128) after random case `case_index` replayed, as raw
    float32."""
    case = obj["random"][case_index]
    cam = next(c for c in obj["cameras"] if c["side"] == 128)
    run_episode(
        eng, ep, case["action"], case["initial_positions"], case["ours"]["approach_steps_taken"]
    )
    eng.hide_gripper()
    depth = np.asarray(eng.depth(cam), dtype="<f4")
    path = os.path.join(dump_dir, f"{engine_name}-{k}-{case_index}.f32")
    depth.tofile(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", required=True)
    ap.add_argument("--engine", required=True, choices=engines.NAMES)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--render-cases", default="", help="OBJ:CASE,... depth dumps after these cases")
    ap.add_argument("--dump-dir", default=None)
    args = ap.parse_args()
    render_cases = {}
    for item in filter(None, args.render_cases.split(",")):
        k, i = item.split(":")
        render_cases.setdefault(int(k), []).append(int(i))
    with open(args.work) as f:
        work = json.load(f)
    work_dir = os.path.dirname(os.path.abspath(args.work))
    try:
        out = measure(
            args.engine,
            work,
            work_dir,
            args.seconds,
            render_cases,
            args.dump_dir or work_dir,
        )
    except Exception as e:
        out = {
            "engine": args.engine,
            "error": f"{type(e).__name__}: {e}",
            "traceback": traceback.format_exc(),
        }
    with open(args.out, "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
