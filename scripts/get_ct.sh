#!/usr/bin/env bash
# The head CT of issue 16 on a fresh clone, without ../shared: the same volume as
# ../shared/datasets/ct_head_invesalius/head_ct_0051.mha, made from Debian's `invesalius-examples`
# (3.1.99998-4, section main, GPL-2; an 18.7 MB download, not in install_deps.sh's default list).
#
# Usage: scripts/get_ct.sh [OUT_DIR]     (default: out/datasets) -> OUT_DIR/ct_head_invesalius/
# Route, first that works:
#   1. $TP_DATASETS (or ../shared/datasets) already has it: it is copied;
#   2. the package is installed (/usr/share/doc/invesalius-examples/examples/Cranium.inv3);
#   3. `apt-get download invesalius-examples` (no root needed) and `dpkg -x` into OUT_DIR/.cache.
# Cranium.inv3 is a gzipped tar holding `main.plist` (geometry: matrix shape [z, y, x], spacing mm)
# and `matrix.dat` (raw int16 little-endian, x fastest). Its voxels go byte for byte into a
# zlib-compressed MetaImage (checked: raw sha256 below). Then TP_DATASETS=OUT_DIR works for the
# tests and tools. Exit codes: 0 ready, 1 failure (message says which step).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out=${1:-$root/out/datasets}
dest="$out/ct_head_invesalius"
mha="$dest/head_ct_0051.mha"
inv3_sha=3b34f11f7c4f557f4c65cd6543c412a2f6ceb0cfecfd9c41184420e02d9b7e2a
raw_sha=d87fd5e6aaf2c4fdf4f3fe28ee3335192fc2464ed8e9682fc78530cb837938da
py=/usr/bin/python3
[ -x "$py" ] || py=python3

if [ -f "$mha" ]; then echo "get_ct: $mha ready"; exit 0; fi
mkdir -p "$dest"
shared="${TP_DATASETS:-$root/../shared/datasets}/ct_head_invesalius/head_ct_0051.mha"
if [ -f "$shared" ]; then
  cp "$shared" "$mha"
  echo "get_ct: copied $shared -> $mha"
  exit 0
fi

inv3=/usr/share/doc/invesalius-examples/examples/Cranium.inv3
if [ ! -f "$inv3" ]; then
  cache="$out/.cache"
  mkdir -p "$cache"
  inv3="$cache/x/usr/share/doc/invesalius-examples/examples/Cranium.inv3"
  if [ ! -f "$inv3" ]; then
    (cd "$cache" && apt-get download invesalius-examples >/dev/null 2>"$cache/apt.log") || {
      echo "get_ct: 'apt-get download invesalius-examples' failed: $(tail -1 "$cache/apt.log")" \
           "(Debian 12 main; or install it: apt-get install invesalius-examples)" >&2
      exit 1
    }
    dpkg -x "$cache"/invesalius-examples_*_all.deb "$cache/x"
  fi
fi
echo "$inv3_sha  $inv3" | sha256sum -c --quiet - ||
  { echo "get_ct: $inv3: sha256 differs from $inv3_sha (another package version?)" >&2; exit 1; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
tar xzf "$inv3" -C "$tmp"
"$py" - "$tmp" "$mha" "$raw_sha" <<'PY'
import glob, hashlib, os, plistlib, sys, zlib
tmp, mha, raw_sha = sys.argv[1:4]
plist = glob.glob(os.path.join(tmp, "**", "main.plist"), recursive=True)
if len(plist) != 1:
    sys.exit(f"get_ct: expected one main.plist in the project, found {len(plist)}")
meta = plistlib.load(open(plist[0], "rb"))
m = meta["matrix"]
if m["dtype"] != "int16":
    sys.exit(f"get_ct: {plist[0]}: matrix.dtype {m['dtype']}, expected int16")
nz, ny, nx = m["shape"]
raw = open(os.path.join(os.path.dirname(plist[0]), m["filename"]), "rb").read()
if len(raw) != nx * ny * nz * 2:
    sys.exit(f"get_ct: matrix.dat holds {len(raw)} bytes; shape {m['shape']} int16 needs {nx*ny*nz*2}")
if hashlib.sha256(raw).hexdigest() != raw_sha:
    sys.exit("get_ct: matrix.dat sha256 differs from the data set's")
sx, sy, sz = meta["spacing"]
data = zlib.compress(raw)
header = (
    "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
    f"CompressedData = True\nCompressedDataSize = {len(data)}\n"
    "TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = 0 0 0\nCenterOfRotation = 0 0 0\n"
    f"ElementSpacing = {sx} {sy} {sz}\nDimSize = {nx} {ny} {nz}\nElementType = MET_SHORT\n"
    "ElementDataFile = LOCAL\n")
with open(mha + ".tmp", "wb") as f:
    f.write(header.encode())
    f.write(data)
os.replace(mha + ".tmp", mha)
print(f"get_ct: {mha}: {nx} x {ny} x {nz} int16, spacing {sx} {sy} {sz} mm ({meta['name']})")
PY
echo "get_ct: source Debian invesalius-examples 3.1.99998-4 (GPL-2), Cranium.inv3" > "$dest/SOURCE.txt"
