#!/bin/sh
# The README's C++ quick start as a user runs it: the bundled crane against a scan written to a
# file (the paper scene's simulated scan), every pair within its margin printed.
# usage: quick_start_test.sh QUICK_START CRANEGUARD SOURCE_DIR WORK_DIR
set -eu
quick_start=$1 cli=$2 src=$3 work=$4
mkdir -p "$work"
"$cli" scan "$src/models/scenes/paper.yaml" -o "$work/paper_scan.ply" >/dev/null
# At q = 0 the booms are level and the TCP is 4 m out at 1.6 m, over the paper scene's box.
"$quick_start" "$src/models/hiab_xs033/crane.urdf" "$work/paper_scan.ply"
