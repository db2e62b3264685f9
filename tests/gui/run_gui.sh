#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# GUI end-to-end test: the built extension in a real Blender 4.3 under Xvfb, driven by real mouse
# clicks and key presses (xdotool), with screenshots (ImageMagick `import`).
#
#   tests/gui/run_gui.sh             on the host, as root: runs itself in the trixie chroot (chroot.sh)
#   tests/gui/run_gui.sh --inside    in the chroot: installs the zip, starts Blender, drives it
#
# Env: PR_ZIP (default dist/photo_resection-<version>.zip), PR_SAMPLE (default
# sample_blend/sample.blend), PR_GUI_TIMEOUT (seconds for the Blender session, default 1800),
# PR_GUI_PHASES (driver.py's phases to run, comma-separated; default all).
#
# Blender starts with no file (a new scene, as a new user sees it) and runs tests/gui/driver.py,
# which does the checks and writes commands for this script to carry out: build/gui/cmd/NNNN holds
# one line ("shot NAME", "grab NAME", "raw NAME", "click X Y", "ctrlclick X Y", "move X Y", "key X Y KEYS",
# "type TEXT", "drag X1 Y1 X2 Y2", "down X Y", "up X Y", "wheel X Y N" or "quit"); this script carries
# it out and answers with
# build/gui/cmd/NNNN.done. Before Blender starts, the user's files are written to build/gui/input:
# the sample's photo (from PR_SAMPLE) and its control points (examples/house_points.csv without u, v);
# the walkthrough saves its file to build/gui/saved. Results: build/gui/NN-name.png and .json per step,
# build/gui/result.json; logs: build/gui/*.log.
# Exit status 0 only if the driver reports {"ok": true} and Blender quit by itself.
set -euo pipefail

HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
VERSION=$(sed -n 's/^version = "\(.*\)"/\1/p' "$ROOT/blender_manifest.toml")
ZIP=${PR_ZIP:-dist/photo_resection-$VERSION.zip}
SAMPLE=${PR_SAMPLE:-sample_blend/sample.blend}
TIMEOUT=${PR_GUI_TIMEOUT:-1800}

log() { echo "run_gui.sh: $*" >&2; }

if [ "${1:-}" != --inside ]; then
    cd "$ROOT"
    [ -f "$ZIP" ] || { log "no extension zip at $ZIP (run: make build)"; exit 2; }
    [ -f "$SAMPLE" ] || { log "no sample scene at $SAMPLE"; exit 2; }
    # Paths must be inside ROOT: only ROOT is bind-mounted into the chroot.
    ZIP=$(realpath --relative-to="$ROOT" "$ZIP")
    SAMPLE=$(realpath --relative-to="$ROOT" "$SAMPLE")
    exec "$HERE/chroot.sh" run "$ROOT" \
        "$(printf '%q ' tests/gui/run_gui.sh --inside "$ZIP" "$SAMPLE" "$TIMEOUT" "${PR_GUI_PHASES:-}")"
fi

# --- Inside the chroot ---------------------------------------------------------------------------
ZIP=$2 SAMPLE=$3 TIMEOUT=$4
export PR_GUI_PHASES=${5:-}  # driver.py: only these phases (for working on one; the test runs all)
cd "$ROOT"
OUT=$ROOT/build/gui
rm -rf "$OUT/cmd" "$OUT/raw" "$OUT/user" "$OUT/input" "$OUT/saved" "$OUT"/*.png "$OUT"/*.json "$OUT"/*.log "$OUT/hello.env"
mkdir -p "$OUT/cmd" "$OUT/raw"
# Blender's user folders (config, extensions) of this run only: never the chroot's /root.
export BLENDER_USER_RESOURCES=$OUT/user
export PR_GUI_OUT=$OUT
T0=$SECONDS
blender -b --factory-startup --command extension install-file -r user_default -e "$ZIP" \
    >"$OUT/install.log" 2>&1 || { cat "$OUT/install.log" >&2; log "installing $ZIP failed"; exit 1; }
log "installed $ZIP in $((SECONDS - T0)) s"

# The user's files, made before Blender starts: the sample's photo (the PNG packed in it, byte for
# byte: no EXIF, so the lens is unknown) and its control points (name, X, Y, Z of the pairs file).
# The walkthrough types these paths into Blender's file browser.
mkdir -p "$OUT/input"
blender -b "$SAMPLE" --python-expr "
import bpy
image = next(i for i in bpy.data.images if i.packed_file)
open('$OUT/input/' + bpy.path.basename(image.filepath), 'wb').write(image.packed_file.data)
" >"$OUT/prepare.log" 2>&1 || { cat "$OUT/prepare.log" >&2; log "extracting the photo failed"; exit 1; }
cut -d, -f1-4 examples/house_points.csv >"$OUT/input/control_points.csv"
# The north_first phase's file: the same points as a surveyor's PNEZD file (northing first, a code).
awk -F, 'NR > 1 { print $1 "," $3 "," $2 "," $4 ",CP" }' examples/house_points.csv >"$OUT/input/control_pnezd.csv"
# The survey_formats and turned_photo phases' files (tests/gui/make_user_files.py): a Leica GSI-16
# file, a Pix4D GCP file, and the sample's photo as a JPEG stored on its side with EXIF Orientation 6.
convert "$OUT/input/house_photo.png" -rotate -90 -strip -quality 90 "$OUT/input/turned_photo.jpg"
# The photo's pixels as the turn_upright phase's upright copy must show them (8-bit RGB, rows from the top).
convert "$OUT/input/house_photo.png" -depth 8 "rgb:$OUT/input/house_photo.rgb"
python3 tests/gui/make_user_files.py "$OUT/input"
cp sample_blend/block.blend "$OUT/input/block.blend"  # the block phase opens it (Ctrl+O)
cp "$SAMPLE" "$OUT/input/sample.blend"  # the project_photo phase opens it (Ctrl+O)
cp "$SAMPLE" "$OUT/input/scene_states.blend"  # the frame_note, render_camera and hidden_moved phases open it
# The imports phase's files: the real fSpy project (tests/data/fspy: fSpy's own defaults.fspy) and a
# COLMAP text model of the block sample's true cameras (tests/gui/make_colmap.py, the core's writer)
# with the block's photos in COLMAP's layout (colmap/images beside colmap/sparse/0).
cp tests/data/fspy/defaults.fspy "$OUT/input/defaults.fspy"
# The colmap_binary phase's model: pycolmap's binary write of tests/data/colmap_binary (no photos).
rm -rf "$OUT/input/colmap_bin" && cp -r tests/data/colmap_binary/bin "$OUT/input/colmap_bin"
python3 tests/gui/make_colmap.py "$OUT/input/colmap" >"$OUT/colmap.log" 2>&1 ||
    { cat "$OUT/colmap.log" >&2; log "writing the COLMAP model failed"; exit 1; }
mkdir -p "$OUT/input/colmap/images"
blender -b "$OUT/input/block.blend" --python-expr "
import bpy
for image in bpy.data.images:
    if image.packed_file:
        open('$OUT/input/colmap/images/' + bpy.path.basename(image.filepath), 'wb').write(image.packed_file.data)
" >"$OUT/prepare-block.log" 2>&1 || { cat "$OUT/prepare-block.log" >&2; log "extracting the block's photos failed"; exit 1; }
log "prepared $(ls "$OUT/input" | tr '\n' ' ')"
# A new empty scene: no file opened, and no startup file in this run's user folders (factory startup).
xvfb-run -a -s '-screen 0 1600x900x24' \
    blender -noaudio --python tests/gui/driver.py >"$OUT/blender.log" 2>&1 &
XVFB_PID=$!
BLENDER_PID=
DEADLINE=$((SECONDS + TIMEOUT))

stop_blender() {  # only the processes this script started, by their id
    local sig i
    for sig in TERM KILL; do
        [ -n "$BLENDER_PID" ] && kill -s "$sig" "$BLENDER_PID" 2>/dev/null
        # xvfb-run stops its X server once Blender has exited.
        for i in $(seq 50); do kill -0 "$XVFB_PID" 2>/dev/null || break; sleep 0.1; done
    done
    kill -0 "$XVFB_PID" 2>/dev/null && kill "$XVFB_PID" 2>/dev/null
    wait "$XVFB_PID" 2>/dev/null || true
}

wait_file() {  # wait_file PATH: 0 once it exists, 1 if Blender has exited, 2 at the deadline
    while [ ! -e "$1" ]; do
        kill -0 "$XVFB_PID" 2>/dev/null || { [ -e "$1" ] && return 0; return 1; }
        [ "$SECONDS" -lt "$DEADLINE" ] || return 2
        sleep 0.05
    done
}

fail() {
    log "$*"
    tail -n 30 "$OUT/blender.log" >&2 || true
    stop_blender
    exit 1
}

rc=0; wait_file "$OUT/hello.env" || rc=$?
[ "$rc" = 0 ] || fail "Blender never ran the driver (status $rc)"
# shellcheck disable=SC1091
. "$OUT/hello.env"
export DISPLAY XAUTHORITY
log "Blender $BLENDER_PID on display $DISPLAY"

n=1
while :; do
    f=$OUT/cmd/$(printf %04d "$n")
    rc=0; wait_file "$f" || rc=$?
    case $rc in
        1) fail "Blender exited before sending command $n" ;;
        2) fail "timed out after $TIMEOUT s waiting for command $n" ;;
    esac
    read -r action a b c <"$f" || true
    log "$((SECONDS - T0)) s: $action ${a:-} ${b:-} ${c:-}"
    case $action in
        shot) import -window root -quality 10 "$OUT/$a.png" ;;  # zlib level 1: 3 times faster
        grab) import -window root -depth 8 "rgb:$OUT/raw/$a.rgb" ;;
        raw) convert "$OUT/$a.png" -depth 8 "rgb:$OUT/raw/$a.rgb" ;;
        click) xdotool mousemove "$a" "$b" click 1 ;;
        ctrlclick) # a click with Ctrl held: Ctrl down a moment before the press, up after the release
            xdotool mousemove "$a" "$b" keydown ctrl; sleep 0.3; xdotool click 1; sleep 0.2; xdotool keyup ctrl ;;
        move) xdotool mousemove "$a" "$b" ;;
        key) xdotool mousemove "$a" "$b" key "$c" ;;
        type) xdotool type --delay 12 "$a${b:+ $b}${c:+ $c}" ;;  # the rest of the line: words too
        drag) # drag X1 Y1 "X2 Y2": onto the point, press, move there in 20 steps of 0.15 s, release;
            # halfway the mouse rests 3 s, as a user looking at the camera (a slow solve can then end
            # before the next events: Blender handles all queued events in one go, timers after them)
            read -r x2 y2 <<<"$c"
            xdotool mousemove "$a" "$b"; sleep 0.5  # Blender places a press where it last saw the mouse
            xdotool mousedown 1
            for i in $(seq 1 20); do
                xdotool mousemove $((a + (x2 - a) * i / 20)) $((b + (y2 - b) * i / 20)); sleep 0.15
                [ "$i" = 10 ] && sleep 3
            done
            sleep 0.3; xdotool mouseup 1 ;;
        down) xdotool mousemove "$a" "$b"; sleep 0.3; xdotool mousedown 1 ;;  # a press, held
        up) xdotool mousemove "$a" "$b"; sleep 0.2; xdotool mouseup 1 ;;  # its release
        wheel) # wheel X Y N: the mouse wheel N notches down there (N < 0: up)
            xdotool mousemove "$a" "$b"; sleep 0.2
            if [ "$c" -lt 0 ]; then btn=4; c=$((-c)); else btn=5; fi
            xdotool click --repeat "$c" --delay 10 "$btn" ;;
        quit) touch "$f.done"; break ;;
        *) fail "unknown command in $f: $action" ;;
    esac
    touch "$f.done"
    n=$((n + 1))
done

# Blender quits by itself after "quit"; give it a while.
end=$((SECONDS + 30))
while kill -0 "$XVFB_PID" 2>/dev/null && [ "$SECONDS" -lt "$end" ]; do sleep 0.1; done
kill -0 "$XVFB_PID" 2>/dev/null && fail "Blender did not quit"
wait "$XVFB_PID" || fail "Blender exited with status $?"
log "Blender session: $((SECONDS - T0)) s"

grep -q '"ok": true' "$OUT/result.json" 2>/dev/null || {
    log "the GUI flow failed: $(grep -h '"error"' "$OUT/result.json" 2>/dev/null)"
    exit 1
}
log "GUI flow passed"
