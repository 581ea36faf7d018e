#!/usr/bin/env bash
# The hydraulics sweep's --jobs threads (one shared scenario, scene and environment, a world per
# run) give the table one thread gives: the sweep's only threaded code, so the tsan preset runs it.
#   hydraulics_jobs_test.sh CRANEGUARD SOURCE_DIR
set -euo pipefail
cg=$1 src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The paper's scenario with 1 s goals: the test is of the threads, not of the runs.
sed -e 's/time_limit: 60/time_limit: 1/g' -e "s|\.\./models/|$src/models/|g" "$src/scenarios/paper.yaml" > "$work/short.yaml"
"$cg" hydraulics "$work/short.yaml" --levels ci --jobs 1 --json > "$work/one.json"
"$cg" hydraulics "$work/short.yaml" --levels ci --jobs 2 --json > "$work/two.json"
/usr/bin/python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
one, two = (json.load(open(f"{w}/{n}.json")) for n in ("one", "two"))
assert one == two, f"--jobs 2 differs from --jobs 1:\n{one}\n{two}"
assert one["scenarios"][0]["runs"] == 2, one
print("--jobs 2 == --jobs 1:", json.dumps(one["scenarios"][0]))
PY
