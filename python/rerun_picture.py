"""Draws what rerun decodes from a shard, for machines where its viewer
cannot run (no display, no GPU): converts the shard with `rerun mcap
convert`, reads the .rrd back with rerun.chunk, and draws the first task's
depth and labels, the first interaction's depth after, and the cloud seen
from above with the gripper's path, into one PNG.

    python rerun_picture.py SHARD.mcap OUT.png
"""

import pathlib
import sys
import tempfile

import numpy as np
from PIL import Image, ImageDraw
from rerun.chunk import RrdReader

from rerun_check import run as rerun_cli  # this folder: one home for calling rerun

PANEL = 256


def first_values(rrd):
    """Per (entity, component), the values of the first time row; and the
    gripper's positions, in order."""
    found, path = {}, []
    for chunk in RrdReader(rrd).stream():
        if chunk.is_static:
            continue
        rb = chunk.to_record_batch()
        for field, column in zip(rb.schema, rb.columns):
            meta = {k.decode(): v.decode() for k, v in (field.metadata or {}).items()}
            component = meta.get("rerun:component")
            key = (chunk.entity_path, component)
            if key == ("/interaction/gripper", "Transform3D:translation"):
                path += [row[0] for row in column.to_pylist() if row]
            if component and key not in found:
                found[key] = column.to_pylist()
    return found, path


def image(values, entity):
    buffer = values[(entity, "Image:buffer")][0][0]
    fmt = values[(entity, "Image:format")][0][0]
    return np.frombuffer(bytes(buffer), dtype="<u2").reshape(fmt["height"], fmt["width"])


def turbo_like(x):
    """A blue-green-yellow-red ramp of x in [0, 1] (0 stays black)."""
    r = np.clip(1.5 - np.abs(4 * x - 3), 0, 1)
    g = np.clip(1.5 - np.abs(4 * x - 2), 0, 1)
    b = np.clip(1.5 - np.abs(4 * x - 1), 0, 1)
    rgb = (np.stack([r, g, b], -1) * 255).astype(np.uint8)
    rgb[x <= 0] = 0
    return rgb


def depth_panel(mm):
    hit = mm > 0
    lo, hi = (mm[hit].min(), mm[hit].max()) if hit.any() else (0, 1)
    x = np.where(hit, 0.1 + 0.9 * (mm - lo) / max(hi - lo, 1), 0)
    return Image.fromarray(turbo_like(x)).resize((PANEL, PANEL), Image.NEAREST)


def label_panel(labels):
    rng = np.random.default_rng(7)
    palette = rng.integers(60, 255, size=(int(labels.max()) + 1, 3), dtype=np.uint8)
    palette[0] = 0
    return Image.fromarray(palette[labels]).resize((PANEL, PANEL), Image.NEAREST)


def top_view(points, path):
    img = Image.new("RGB", (PANEL, PANEL), "white")
    draw = ImageDraw.Draw(img)
    cloud = np.asarray(points, dtype=float)
    xy = cloud[:, :2]
    lo, hi = xy.min(0) - 0.1, xy.max(0) + 0.1
    if len(path):
        trail = np.asarray(path, dtype=float)[:, :2]
        lo, hi = np.minimum(lo, trail.min(0) - 0.05), np.maximum(hi, trail.max(0) + 0.05)
    scale = (PANEL - 1) / (hi - lo).max()

    def px(p):
        return ((p[0] - lo[0]) * scale, PANEL - 1 - (p[1] - lo[1]) * scale)

    z = cloud[:, 2]
    shade = turbo_like(0.1 + 0.9 * (z - z.min()) / max(np.ptp(z), 1e-6))
    for p, c in zip(xy, shade):
        x, y = px(p)
        draw.rectangle((x - 1, y - 1, x + 1, y + 1), fill=tuple(int(v) for v in c))
    if len(path) > 1:
        draw.line([px(p) for p in trail], fill="black", width=2)
        x, y = px(trail[0])
        draw.ellipse((x - 3, y - 3, x + 3, y + 3), outline="black")
    return img


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    shard, out = argv
    with tempfile.TemporaryDirectory() as tmp:
        rrd = str(pathlib.Path(tmp) / "shard.rrd")
        rerun_cli(["mcap", "convert", shard, "-o", rrd])
        values, path = first_values(rrd)
        panels = [
            ("depth before (rerun Image)", depth_panel(image(values, "/task/depth_before"))),
            ("labels before", label_panel(image(values, "/task/labels_before"))),
            ("depth after, 1st action", depth_panel(image(values, "/interaction/depth_after"))),
            (
                "cloud from above + gripper path",
                top_view(values[("/task/cloud", "Points3D:positions")][0], path[:32]),
            ),
        ]
    sheet = Image.new("RGB", (PANEL * len(panels), PANEL + 20), "white")
    draw = ImageDraw.Draw(sheet)
    for i, (title, panel) in enumerate(panels):
        sheet.paste(panel, (i * PANEL, 20))
        draw.text((i * PANEL + 4, 4), title, fill="black")
    pathlib.Path(out).parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
