"""Turns an MCAP shard into a rerun recording with rerun's own converter,
verifies it with rerun's own check, and prints as JSON what rerun made of
each channel: per entity path, its rows and the components it holds.

    python rerun_check.py SHARD.mcap OUT.rrd

Runs `rerun mcap convert SHARD -o OUT.rrd` and `rerun rrd verify OUT.rrd`
(the `rerun` of this venv), then reads OUT.rrd back with rerun.chunk.
"""

import json
import pathlib
import subprocess
import sys

from rerun.chunk import RrdReader


def run(args):
    rerun = pathlib.Path(sys.executable).with_name("rerun")
    done = subprocess.run([str(rerun), *args], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"rerun {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")


def entities(rrd):
    """Per entity path: the archetypes and components rerun logged there,
    and, per time row, the log time, image sizes and point counts."""
    found = {}
    for chunk in RrdReader(rrd).stream():
        e = found.setdefault(
            chunk.entity_path,
            {"archetypes": set(), "components": set(), "log_time_ns": [],
             "image_sizes": [], "points": [], "transforms": 0},
        )
        rb = chunk.to_record_batch()
        for field, column in zip(rb.schema, rb.columns):
            meta = {k.decode(): v.decode() for k, v in (field.metadata or {}).items()}
            if "rerun:archetype" in meta:
                e["archetypes"].add(meta["rerun:archetype"])
            component = meta.get("rerun:component")
            if component:
                e["components"].add(component)
            if chunk.is_static:
                continue  # the channel's description, logged once
            if field.name == "message_log_time":
                e["log_time_ns"] += [t.value for t in column]
            elif component == "Image:format":
                e["image_sizes"] += [[f["width"], f["height"]] for row in column.to_pylist() for f in row]
            elif component == "Points3D:positions":
                e["points"] += [len(row) for row in column.to_pylist()]
            elif component == "Transform3D:translation":
                e["transforms"] += sum(1 for row in column.to_pylist() if row)
    out = {}
    for path, e in sorted(found.items()):
        e["archetypes"] = sorted(e["archetypes"])
        e["components"] = sorted(e["components"])
        out[path] = e
    return out


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    shard, rrd = argv
    run(["mcap", "convert", shard, "-o", rrd])
    run(["rrd", "verify", rrd])
    print(json.dumps(entities(rrd)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
