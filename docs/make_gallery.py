"""The gallery: pictures drawn from the repository's meshes by the ``lineart`` command.

    python docs/make_gallery.py            # all pictures into docs/gallery/ (needs lineart[preview])
    python docs/make_gallery.py nut-iso    # only the named ones

Each picture is one ``lineart render`` command from :data:`GALLERY`, run as written (from the
repository root) into an SVG in a temporary folder, then rasterized with
:func:`lineart.output.raster.svg_to_png` (page drawings at :data:`PAGE_DPI`) and stored as a
palette PNG. The documentation's gallery page (built by ``docs/hooks.py`` through
:func:`gallery_markdown`) shows every picture with the same command, so the page and the
pictures come from one table.
"""

from __future__ import annotations

import io
import shlex
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "gallery"
#: Raster resolution of page-mode (millimetre) drawings, dots per inch: A4 is 595 px wide.
PAGE_DPI = 72.0
#: Colours kept in each stored PNG (palette images keep the repository small).
COLOURS = 64


@dataclass(frozen=True)
class Picture:
    """One gallery picture: ``name`` (the PNG's stem), ``title``, ``section``, a caption, and
    the ``lineart`` arguments that draw it (``-o NAME.svg`` is added)."""

    name: str
    section: str
    title: str
    caption: str
    args: str

    @property
    def command(self) -> str:
        """The command as one line."""
        return f"lineart {self.args} -o {self.name}.svg"

    def shell_lines(self, width: int = 44) -> str:
        """The command wrapped into shell lines of at most about ``width`` characters
        (backslash continuations), for the gallery's narrow columns."""
        lines: list[str] = []
        words = shlex.split(self.command)
        current = words[0]
        for w in words[1:]:
            if w.startswith("-") and len(current) + 1 + len(w) > width:
                lines.append(current + " \\")
                current = "    " + shlex.quote(w)
            else:
                current += " " + shlex.quote(w)
        return "\n".join([*lines, current])


GALLERY: tuple[Picture, ...] = (
    Picture(
        "nut-iso",
        "Lines",
        "Line drawing",
        (
            "Silhouettes and creases (edges whose faces turn by more than 40 degrees here; 60 by default) "
            "of the auto-framed iso view, one layer per line type."
        ),
        "render examples/nut.ply --size 600x600 --crease 40",
    ),
    Picture(
        "openscad-hidden",
        "Lines",
        "Hidden lines",
        "`--hidden` adds the hidden pieces of every line type, dashed, in a `hidden` layer.",
        "render tests/data/openscad_example001.stl --size 600x600 --hidden",
    ),
    Picture(
        "blobby-smooth",
        "Lines",
        "Smooth contours and suggestive contours",
        "The smooth surface's contour instead of the zig-zag mesh silhouette, with suggestive "
        "contours and the light terminator.",
        "render tests/data/blobby-shuffled.off --size 600x600 --contours smooth --suggestive --terminator",
    ),
    Picture(
        "triceratops-tones",
        "Tones and hatching",
        "Shaded tones",
        "Three flat cel-shaded tones under the lines (`shadow`, `mid`, `highlight`), exact "
        "polygons in a `tones` layer.",
        "render tests/data/triceratops.off --up-axis y --size 600x600 --tones 3",
    ),
    Picture(
        "airplane-hatch",
        "Tones and hatching",
        "Hatching",
        "Each tone turned into parallel lines clipped to its regions (`hatch-<tone>` layers): "
        "the darkest tone cross-hatched, the lightest left blank.",
        "render tests/data/airplane.ply --size 600x600 --hatch --no-tones",
    ),
    Picture(
        "triceratops-technical",
        "Line styles",
        "Style `technical`",
        "Weights by line type, a heavier outline.",
        "render tests/data/triceratops.off --up-axis y --size 600x600 --style technical",
    ),
    Picture(
        "triceratops-ink",
        "Line styles",
        "Style `ink`",
        "Width varying with depth, tapered free ends.",
        "render tests/data/triceratops.off --up-axis y --size 600x600 --style ink",
    ),
    Picture(
        "triceratops-sketch",
        "Line styles",
        "Style `sketch`",
        "Two or three wandering, overshooting strokes per chain (seeded: the same bytes every run).",
        "render tests/data/triceratops.off --up-axis y --size 600x600 --style sketch",
    ),
    Picture(
        "triceratops-plotter",
        "Line styles",
        "Style `plotter`",
        "Single pen-width polylines, wide strokes as parallel passes, dashes cut into pieces.",
        "render tests/data/triceratops.off --up-axis y --size 600x600 --style plotter",
    ),
    Picture(
        "nut-sheet",
        "Sheets and plots",
        "Orthographic sheet",
        "Front, top and right views in third-angle projection with an iso view in the free "
        "corner, aligned, at one scale, labelled in a single-stroke font, on an A4 page.",
        "render examples/nut.ply --crease 40 --sheet front,top,right,iso --landscape",
    ),
    Picture(
        "airplane-plot",
        "Sheets and plots",
        "Plot-ready page",
        "A4 in millimetres, every segment drawn once, simplified and ordered for little pen "
        "travel; hatched tones and numbered pen layers.",
        "render tests/data/airplane.ply --plot --page A4 --landscape --hatch --pen-layers",
    ),
)


def gallery_markdown() -> str:
    """The gallery page (Markdown), pictures from ``gallery/NAME.png``."""
    lines = [
        "# Gallery",
        "",
        "<!-- generated from the table in docs/make_gallery.py by docs/hooks.py -->",
        "",
        (
            "Every picture is the SVG drawn by the command under it, run from the repository's root "
            "on its own meshes (`examples/` and `tests/data/`), then rasterized by lineart's own "
            f"`lineart.output.raster.svg_to_png` (page drawings at {PAGE_DPI:g} dpi). "
            "`python docs/make_gallery.py` makes them all again."
        ),
        "",
    ]
    sections: dict[str, list[Picture]] = {}
    for pic in GALLERY:
        sections.setdefault(pic.section, []).append(pic)
    for section, pictures in sections.items():
        lines += [f"## {section}", "", '<div class="grid" markdown>', ""]
        for pic in pictures:
            lines += [
                "<div markdown>",
                "",
                f"### {pic.title}",
                "",
                f"![{pic.title}](gallery/{pic.name}.png)",
                "",
                pic.caption,
                "",
                "```bash",
                pic.shell_lines(),
                "```",
                "",
                "</div>",
                "",
            ]
        lines += ["</div>", ""]
    lines += [
        "## Print and CAD",
        "",
        '<div class="grid" markdown>',
        "",
        "<div markdown>",
        "",
        "### A layered PDF page",
        "",
        "![a PDF page as poppler draws it](output-pictures/pdf-page.png)",
        "",
        "`-o drawing.pdf`: vector only, one PDF layer per drawing layer ([outputs](outputs.md)).",
        "",
        "</div>",
        "",
        "<div markdown>",
        "",
        "### A DXF drawn back by ezdxf",
        "",
        "![a DXF drawn back by ezdxf](output-pictures/dxf-render.png)",
        "",
        "`-o drawing.dxf`: one CAD layer per drawing layer, hidden lines with the HIDDEN linetype.",
        "",
        "</div>",
        "",
        "</div>",
        "",
        "These two are made by `python docs/make_output_pictures.py`.",
        "",
    ]
    return "\n".join(lines).rstrip() + "\n"


def make(pic: Picture, folder: Path) -> Path:
    """Run ``pic``'s command into ``folder`` and store its PNG in :data:`OUT`; returns the PNG."""
    from PIL import Image

    from lineart.cli import main
    from lineart.output.raster import svg_to_png

    svg = folder / f"{pic.name}.svg"
    status = main([*shlex.split(pic.args), "-o", str(svg), "--quiet"])
    if status != 0:
        raise SystemExit(f"{pic.command}: exit status {status}")
    png = svg_to_png(svg.read_text(encoding="utf-8"), dpi=PAGE_DPI)
    with Image.open(io.BytesIO(png)) as img:
        small = img.convert("RGB").quantize(COLOURS)
    path = OUT / f"{pic.name}.png"
    tmp = path.with_suffix(".png.tmp")
    small.save(tmp, format="PNG", optimize=True)
    tmp.replace(path)  # atomic: a failed run leaves the old picture
    return path


def main(names: list[str]) -> None:
    import os

    unknown = set(names) - {p.name for p in GALLERY}
    if unknown:
        raise SystemExit(f"unknown pictures: {', '.join(sorted(unknown))}")
    OUT.mkdir(exist_ok=True)
    os.chdir(ROOT)  # the commands name meshes relative to the repository
    with tempfile.TemporaryDirectory() as tmp:
        for pic in GALLERY:
            if not names or pic.name in names:
                path = make(pic, Path(tmp))
                print(f"{path.relative_to(ROOT)}  {path.stat().st_size // 1024} KiB")


if __name__ == "__main__":
    main(sys.argv[1:])
