"""Make the README's line-style pictures: three shared test meshes drawn in every style preset,
rasterized with resvg-py (``pip install 'lineart[preview]'``), one strip per mesh in ``docs/images/``.

    python docs/make_style_pictures.py
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

import lineart
from lineart.output.raster import svg_to_png

HERE = Path(__file__).parent
DATA = HERE.parent / "tests" / "data"
PRESETS = ("none", "technical", "ink", "sketch", "plotter")
#: (mesh, view, up axis, hidden lines)
SCENES = (
    ("triceratops.off", "iso", "y", False),
    ("pinion.off", "top", None, True),
    ("airplane.ply", "iso", None, True),
)
SIZE = 440


def strip(mesh: str, view: str, up_axis: str | None, hidden: bool) -> Image.Image:
    drawing = lineart.render(DATA / mesh, view=view, up_axis=up_axis, size=(SIZE, SIZE), hidden=hidden)
    images = []
    for preset in PRESETS:
        svg = drawing.svg_string() if preset == "none" else drawing.svg_string(style=preset)
        images.append(np.asarray(Image.open(io.BytesIO(svg_to_png(svg))).convert("L")))
    ink = np.any(np.stack(images) < 250, axis=0)
    ys, xs = np.nonzero(ink)
    m = 8
    box = (max(xs.min() - m, 0), max(ys.min() - m, 0), min(xs.max() + m, SIZE), min(ys.max() + m, SIZE))
    w, h = box[2] - box[0], box[3] - box[1]
    out = Image.new("L", (w * len(PRESETS), h + 18), 255)
    pen = ImageDraw.Draw(out)
    for i, (preset, im) in enumerate(zip(PRESETS, images)):
        out.paste(Image.fromarray(im).crop(box), (i * w, 18))
        pen.text((i * w + 6, 3), "default" if preset == "none" else preset, fill=0)
    return out


def main() -> None:
    for mesh, view, up, hidden in SCENES:
        path = HERE / "images" / f"styles-{Path(mesh).stem}.png"
        strip(mesh, view, up, hidden).quantize(16).save(path, optimize=True)  # 16 greys: small files
        print(path)


if __name__ == "__main__":
    main()
