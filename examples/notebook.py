# %% [markdown]
# # lineart in a notebook: iterate on camera and style, check against a render
#
# Open this file as a notebook (Jupyter with jupytext, or VS Code's "# %%" cells), or run it as
# a script: `python examples/notebook.py` writes the pictures into `examples/out/`.
# Needs `pip install -e '.[preview]'` (pyvista, resvg-py, pillow); for pyvista's interactive
# notebook backend also `pip install 'pyvista[jupyter]'`.

# %%
from pathlib import Path

import numpy as np

import lineart
from lineart.inspect.compare import compare
from lineart.inspect.preview import preview

HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path("examples").resolve()
OUT = HERE / "out"
OUT.mkdir(exist_ok=True)

renderer = lineart.Renderer(HERE / "nut.ply")  # cleaned mesh + Embree scene, reused below

# %% [markdown]
# A `Drawing` shows itself inline (`_repr_svg_`): change the camera or the crease angle and
# re-run the cell.

# %%
drawing = renderer.render(view="iso", size=(640, 480), crease_deg=40, hidden=True)
drawing  # noqa: B018 - displayed inline by Jupyter

# %%
centre, size = renderer.mesh.bounds.mean(axis=0), renderer.mesh.scale  # world units
camera = lineart.Camera(
    eye=centre + size * np.array([1.0, -1.4, 0.9]),
    target=centre,
    up=[0, 0, 1],
    fov_deg=25,
    ortho_height=None,
    width=640,
    height=480,
)
drawing = renderer.render(camera, crease_deg=40, hidden=True)
drawing.to_svg(OUT / "nut.svg")
drawing  # noqa: B018

# %% [markdown]
# The same classification in 3D: silhouettes red, borders blue, creases green, material lines
# purple, hidden lines faint grey, seen through the drawing's camera. In Jupyter, `.show()`
# draws it inline with pyvista's notebook backend (`jupyter_backend="trame"` to rotate it,
# `"static"` for a picture); in a script, `screenshot` renders off-screen.

# %%
plotter = preview(renderer, drawing=drawing, off_screen=True)
plotter.screenshot(str(OUT / "nut-preview.png"))
# plotter.show(jupyter_backend="static")   # in a notebook
plotter.close()

# %% [markdown]
# Check the SVG against a pyvista render through the same camera: line precision and recall
# against the render's own edges (Sobel over its depth and normal buffers) within 2 px.
# Overlay: render grey, SVG lines red (orange where the render shows no edge), render edges the
# SVG misses blue.

# %%
result = compare(renderer, drawing.svg_string())
print({k: result.report()[k] for k in ("line_precision", "line_recall", "tolerance_px", "tone_agreement")})
result.save(OUT / "nut-compare.png")  # also nut-compare-side.png and nut-compare.json

# %%
# in a notebook: show the overlay inline
try:
    from PIL import Image

    Image.fromarray(result.overlay())
except ImportError:
    pass
