#!/usr/bin/env bash
# The base install on its own: build the wheel, install it alone (no extras) into a fresh
# temporary venv, and render every mesh format lineart claims to read with `lineart render`:
# PLY (ASCII and binary), STL, OFF, GLB, glTF (JSON + .bin buffers) and an OBJ+MTL whose text
# is Latin-1, not UTF-8. Each SVG must exist and hold paths. Exit status 1 on any failure.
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

# glTF (JSON + external buffers) made from a shared mesh by the installed trimesh
mkdir -p gltf
"$py" - "$repo/tests/data/nut.ply" gltf <<'EOF'
import sys
from pathlib import Path

import trimesh

for name, data in trimesh.load_mesh(sys.argv[1]).export(file_type="gltf").items():
    (Path(sys.argv[2]) / name).write_bytes(data)
EOF

meshes=(
    "$repo/tests/data/airplane.ply"
    "$repo/tests/data/nut.ply"
    "$repo/tests/data/openscad_example001.stl"
    "$repo/tests/data/pinion.off"
    "$repo/tests/data/yxa.glb"
    "$tmp/gltf/model.gltf"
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
echo "wheel-alone: $(( $(date +%s) - start )) s in all (wheel build, venv, install, ${#meshes[@]} renders)"
exit "$failed"
