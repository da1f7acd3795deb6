# %% [markdown]
# # lineart studio in a notebook
#
# Open this file as a notebook (Jupyter with jupytext, or VS Code's "# %%" cells). `show` starts
# a studio server on 127.0.0.1 in the background (once per set of meshes, kept while the kernel
# lives) and returns an iframe of the page: orbit the mesh, tune the options, export the SVG,
# the camera JSON or the equivalent `lineart render` command.
# Needs `pip install -e '.[studio]'` (and IPython, which Jupyter has).

# %%
from pathlib import Path

import lineart.studio

HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path("examples").resolve()
lineart.studio.show(HERE / "nut.ply", view="iso", size=(640, 480), hidden=True)

# %% [markdown]
# A camera found in the page (export "camera JSON") renders the same drawing in Python:
#
# ```python
# drawing = lineart.render(HERE / "nut.ply", "nut-camera.json", hidden=True)
# ```
