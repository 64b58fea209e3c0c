#!/bin/sh
# New College (Cummins & Newman 2008) as a trajectory the renderer accepts: a FORWARD-looking camera
# at the positions of the LEFT images only, with a times file.
#
#   sh tools/make_newcollege_path.sh OUTDIR [SHARED_DIR]      (SHARED_DIR defaults to ../shared)
#   -> OUTDIR/newcollege_left_coordinates.txt, OUTDIR/newcollege_poses.txt, OUTDIR/newcollege_times.txt
#
# * ImageCollectionCoordinates.txt interleaves left (odd: 0001.jpg, 0003.jpg, ...) and right (even)
#   images taken at the same place; frame k of the output is image 2k+1 (1073 frames).
# * SHARED/tools/gps_to_kitti.py makes the poses: x = easting, z = northing, y = 0, NaN rows
#   (81 of the left images) linearly interpolated, heading = smoothed direction of travel
#   (+-5 frames), no yaw offset: the camera looks forward, not sideways as the real one did.
# * Times: the file has none. The images were taken about every 1.5 m of travel (Cummins & Newman;
#   the positions agree: median 1.58 m between consecutive left images), at an unrecorded speed.
#   We space the frames 1.5 s apart, i.e. a robot at walking pace (~1 m/s, ~1.6 m per frame).
set -eu
OUT=${1:?usage: make_newcollege_path.sh OUTDIR [SHARED_DIR]}
S=${2:-../shared}
mkdir -p "$OUT"
awk 'NR % 2 == 1' "$S/data/gt/newcollege/ImageCollectionCoordinates.txt" > "$OUT/newcollege_left_coordinates.txt"
/usr/bin/python3 "$S/tools/gps_to_kitti.py" "$OUT/newcollege_left_coordinates.txt" "$OUT/newcollege_poses.txt" \
    --yaw-pattern 0 --smooth 5
awk '{ printf "%e\n", (NR - 1) * 1.5 }' "$OUT/newcollege_poses.txt" > "$OUT/newcollege_times.txt"
echo "$(wc -l < "$OUT/newcollege_poses.txt") poses, $(wc -l < "$OUT/newcollege_times.txt") times in $OUT" >&2
