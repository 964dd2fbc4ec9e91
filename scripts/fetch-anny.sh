#!/usr/bin/env bash
# Fetches the source data of the reference body: the PyPI wheel anny==0.6.2 (code and meshes
# Apache-2.0, MakeHuman-derived assets CC0; "Anny, NAVER Corp." and MakeHuman), checks its sha256 and
# extracts the two files repose uses. Nothing of it is committed.
#
# Cache folder: $REPOSE_CACHE, else $XDG_CACHE_HOME/repose, else ~/.cache/repose. Prints the folder.
set -euo pipefail

VERSION=0.6.2
SHA256=bad70bdc2be0dfa9880d60129c3a1339678f08f493184f637dc2825c3e27b8d2
WHEEL=anny-${VERSION}-py3-none-any.whl
FILES=(anny/data/topology/notoes.obj anny/data/mpfb2/rigs/standard/rig.default.json)

CACHE="${REPOSE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/repose}"
DIR="$CACHE/anny-$VERSION"
mkdir -p "$DIR"

check() { echo "$SHA256  $1" | sha256sum -c --status; }

if [ ! -f "$DIR/$WHEEL" ] || ! check "$DIR/$WHEEL"; then
    rm -f "$DIR/$WHEEL"
    if [ -n "${ANNY_WHEEL:-}" ] && [ -f "$ANNY_WHEEL" ]; then
        cp "$ANNY_WHEEL" "$DIR/$WHEEL"
    else
        PIP=$(command -v pip3 || command -v pip || true)
        if [ -z "$PIP" ]; then
            echo "fetch-anny: pip is needed (python3 -m pip)" >&2
            exit 1
        fi
        "$PIP" download --no-deps --only-binary=:all: --dest "$DIR" "anny==$VERSION" >&2
    fi
fi
if ! check "$DIR/$WHEEL"; then
    echo "fetch-anny: $DIR/$WHEEL does not have sha256 $SHA256" >&2
    exit 1
fi
python3 - "$DIR/$WHEEL" "$DIR" "${FILES[@]}" <<'PY'
import sys, zipfile, os
wheel, out, names = sys.argv[1], sys.argv[2], sys.argv[3:]
with zipfile.ZipFile(wheel) as z:
    for n in names:
        dest = os.path.join(out, n)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        with z.open(n) as src, open(dest + ".tmp", "wb") as dst:
            dst.write(src.read())
        os.replace(dest + ".tmp", dest)
PY
echo "$DIR"
