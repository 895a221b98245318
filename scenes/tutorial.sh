#!/bin/sh
# The tutorial's steps 4-7 with its own command lines, word for word (see commands.sh), run
# by whatever oconv, rview, ximage, rpict and pfilt are first on PATH. To run pyrad's:
#
#     pyrad shims ~/.pyrad-shims && export PATH="$HOME/.pyrad-shims:$PATH"
#     sh scenes/tutorial.sh [WORKDIR]            # default WORKDIR: ./tutorial_run
#
# With a real Radiance first on PATH the same script runs Radiance. rview and ximage show
# their pictures in a window where there is a display; pyrad's write rview.png and
# beach_probe.png otherwise. rview waits for 'q' on a terminal (as the tutorial's does) and
# goes on at the end of its input otherwise (e.g. `sh tutorial.sh < /dev/null`).
#
# The tutorial's light probe (beach_probe.hdr) is not shipped with pyrad: put it in WORKDIR
# (or beside this script) to use it; otherwise a stand-in is made from a clear sunset sky
# (sunset_sky.rad) with gensky, rpict and pflip, the way `pyrad demo` makes its probe.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
work=${1:-tutorial_run}
for program in oconv rview ximage rpict pfilt pflip; do
    if ! command -v "$program" >/dev/null 2>&1; then
        echo "tutorial.sh: '$program' is not on PATH (see the top of this script)" >&2
        exit 1
    fi
done
mkdir -p "$work"
cd "$work"
cp "$here/scene.rad" "$here/camera.vp" "$here/sunset_sky.rad" .
chmod u+w scene.rad camera.vp sunset_sky.rad    # the copies are edited and replaced below
# angmap.cal ships with pyrad, not with Radiance: the current directory is searched first.
if [ -f "$here/../cal/angmap.cal" ] && [ ! -f angmap.cal ]; then
    cp "$here/../cal/angmap.cal" .
fi
if [ ! -f beach_probe.hdr ] && [ -f "$here/beach_probe.hdr" ]; then
    cp "$here/beach_probe.hdr" .
fi
if [ ! -f beach_probe.hdr ]; then
    echo "tutorial.sh: no beach_probe.hdr: making a stand-in from a sunset sky" >&2
    oconv sunset_sky.rad > sky.oct
    rpict -w -vta -vp 0 0 0 -vd 0 -1 0 -vu 0 0 1 -vh 360 -vv 360 -x 512 -y 512 -ps 1 sky.oct > probe.hdr
    pflip -c -h probe.hdr beach_probe.hdr
fi

set -x
# Step 4: traditional light source
oconv scene.rad > scene.oct
rview -vf camera.vp scene.oct
# Step 5: view the probe
ximage beach_probe.hdr
# Step 6-7: IBL. The tutorial edits scene.rad (the light source commented out, the
# environment appended); scene_ibl.rad is that edit.
cp "$here/scene_ibl.rad" scene.rad
oconv scene.rad > scene.oct
rview -ab 1 -ar 5000 -aa 0.08 -ad 128 -as 64 -st 0 -sj 1 -lw 0 -lr 8 -vf camera.vp scene.oct
rpict -x 800 -y 800 -t 30 -ab 1 -ar 5000 -aa 0.08 -ad 128 -as 64 -st 0 -sj 1 -lw 0 -lr 8 -vf camera.vp scene.oct > render.hdr
# high quality: render 3000x3000 and filter down
pfilt -1 -x /3 -y /3 -r 1 render.hdr > filtered.hdr
set +x
echo "tutorial.sh: done; pictures in $(pwd): render.hdr filtered.hdr" >&2
