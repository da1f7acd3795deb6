#!/usr/bin/env bash
# The base install on its own: build the wheel, install it alone (no extras) into a fresh
# temporary venv, and render every mesh format lineart claims to read with `lineart render`:
# PLY (ASCII and binary), STL (ASCII, and binary with a header that is not UTF-8), OFF (and one
# with a Latin-1 comment), GLB, glTF (JSON + .bin buffers) and an OBJ+MTL whose text is
# Latin-1, not UTF-8. Each SVG must exist and hold paths. Exit status 1 on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
start=$(date +%s)
export PIP_DISABLE_PIP_VERSION_CHECK=1
tmp=$(mktemp -d "${TMPDIR:-/tmp}/lineart-wheel-alone.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

python3 -m pip wheel -q --no-deps -w "$tmp/dist" "$repo"
wheel=$(ls "$tmp"/dist/lineart-*.whl)
python3 -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q "$wheel"
echo "wheel-alone: installed $(basename "$wheel") and its dependencies only:"
"$tmp/venv/bin/pip" freeze | sed 's/^/  /'

# everything below runs outside the source tree, so only the installed wheel can be imported
cd "$tmp"
py="$tmp/venv/bin/python"
lineart="$tmp/venv/bin/lineart"
version=$("$py" -c 'import lineart; print(lineart.__version__)')
if [ "$("$lineart" --version)" != "lineart $version" ]; then
    echo "wheel-alone: FAIL: lineart --version says '$("$lineart" --version)', the package $version" >&2
    exit 1
fi
if ! "$py" -c 'import importlib.resources as r; assert r.files("lineart").joinpath("py.typed").is_file()'; then
    echo "wheel-alone: FAIL: lineart/py.typed is not in the wheel" >&2
    exit 1
fi

# variants made from shared meshes by the installed trimesh: glTF (JSON + external buffers),
# a binary STL whose 80-byte header is not text, an OFF with a Latin-1 comment (read with
# charset-normalizer)
mkdir -p gltf
"$py" - "$repo/tests/data" <<'EOF'
import sys
from pathlib import Path

import trimesh

data = Path(sys.argv[1])
for name, blob in trimesh.load_mesh(data / "nut.ply").export(file_type="gltf").items():
    (Path("gltf") / name).write_bytes(blob)
stl = bytearray(trimesh.load_mesh(data / "openscad_example001.stl").export(file_type="stl"))
stl[:80] = (b"COLOR=\xff\xfe\x80\x00 MATERIAL=\xe6\xf8\xe5 " + bytes(range(200, 256)))[:80]
Path("binary-header.stl").write_bytes(bytes(stl))
off = (data / "pinion.off").read_bytes()
Path("latin1-comment.off").write_bytes(off.replace(b"\n", b"\n# tandhjul, m\xe6rket\n", 1))
EOF

meshes=(
    "$repo/tests/data/airplane.ply"
    "$repo/tests/data/nut.ply"
    "$repo/tests/data/openscad_example001.stl"
    "$repo/tests/data/pinion.off"
    "$repo/tests/data/yxa.glb"
    "$tmp/gltf/model.gltf"
    "$tmp/binary-header.stl"
    "$tmp/latin1-comment.off"
    "$repo/tests/data/regr01/regr01.obj"
)
failed=0
for mesh in "${meshes[@]}"; do
    name=$(basename "$mesh")
    svg="$tmp/out-$name.svg"
    t0=$EPOCHREALTIME
    if ! "$lineart" render "$mesh" -o "$svg" -q 2>"$tmp/err"; then
        echo "wheel-alone: FAIL $name: $(tail -n 1 "$tmp/err")" >&2
        failed=1
        continue
    fi
    # the SVG must parse and hold at least one non-empty path
    if ! paths=$("$py" - "$svg" <<'EOF'
import sys
from xml.etree import ElementTree as ET

root = ET.parse(sys.argv[1]).getroot()
n = sum(1 for el in root.iter("{http://www.w3.org/2000/svg}path") if el.get("d", "").strip())
print(n)
sys.exit(0 if n > 0 else 1)
EOF
    ); then
        echo "wheel-alone: FAIL $name: the SVG has no paths" >&2
        failed=1
        continue
    fi
    printf 'wheel-alone: ok   %-26s %4d paths  %5.1f s\n' "$name" "$paths" "$(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { print b - a }')"
done
echo "wheel-alone: $(( $(date +%s) - start )) s (wheel build, venv, install, ${#meshes[@]} renders; not the clean-up)"
exit "$failed"
