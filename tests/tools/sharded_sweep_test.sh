#!/usr/bin/env bash
# A sweep run as 2 shards through GNU parallel (scripts/sweep-parallel) and merged gives the table
# of the same sweep run in one process; merge-sweep refuses a missing or repeated shard.
#   sharded_sweep_test.sh CRANEGUARD SOURCE_DIR
set -euo pipefail
cg=$1 src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The paper's scenario with short time limits: the test is of the bookkeeping, not of the runs.
sed -e 's/time_limit: 60/time_limit: 2/g' -e "s|\.\./models/|$src/models/|g" "$src/scenarios/paper.yaml" > "$work/short.yaml"
"$cg" simulate "$work/short.yaml" --sweep 3 --seed 5 --sweep-backends eobb --records "$work/one.json" --json > "$work/one_table.json"
CRANEGUARD=$cg JOBS=2 "$src/scripts/sweep-parallel" "$work/short.yaml" 3 "$work/shards" --seed 5 --sweep-backends eobb > /dev/null
"$cg" merge-sweep "$work/one.json" --json > "$work/one_merged.json"
/usr/bin/python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
one = json.load(open(f"{w}/one_table.json"))
merged_one = json.load(open(f"{w}/one_merged.json"))
sharded = json.load(open(f"{w}/shards/table.json"))
assert one == merged_one, "merge-sweep of the unsharded records differs from the unsharded table"
def untimed(table):
    for v in table["variants"]:
        v.pop("query_us", None)
    return table
assert untimed(one) == untimed(sharded), f"sharded table differs:\n{one}\n{sharded}"
assert one["runs"] == 3 and sum(v["runs"] for v in one["variants"]) == 6, one
recs = {(r["run"], r["variant"]) for r in json.load(open(f"{w}/one.json"))["records"]}
assert len(recs) == 6
print("sharded == unsharded:", json.dumps(untimed(sharded)["variants"]))
PY
if "$cg" merge-sweep "$work/shards/shard-1-of-2.json" 2> "$work/err"; then echo "a missing shard was accepted"; exit 1; fi
grep -q "a shard is missing" "$work/err"
if "$cg" merge-sweep "$work/shards/shard-1-of-2.json" "$work/shards/shard-1-of-2.json" 2> "$work/err"; then echo "a repeated shard was accepted"; exit 1; fi
grep -q "appears twice" "$work/err"
if "$cg" merge-sweep "$work/shards/shard-1-of-2.json" "$work/one.json" 2> "$work/err"; then echo "shards of different sweeps were merged"; exit 1; fi
grep -q "belongs to another sweep" "$work/err"
if "$cg" simulate "$work/short.yaml" --sweep 3 --shard 3/2 2> "$work/err"; then echo "--shard 3/2 accepted"; exit 1; fi
grep -q -- "--shard" "$work/err"
# Every output checked before any is written, and no input replaced: a --records that cannot be
# written leaves --csv unwritten; --records naming the scenario is refused before the first run.
if "$cg" merge-sweep "$work/one.json" --csv "$work/merged.csv" --records "$work/no_such_folder/r.json" 2> "$work/err"; then
  echo "an unwritable --records was accepted"; exit 1; fi
grep -q "no_such_folder/r.json" "$work/err"
test ! -e "$work/merged.csv" || { echo "--csv was written although --records could not be"; exit 1; }
cp "$work/one.json" "$work/one.keep"
if "$cg" merge-sweep "$work/one.json" --records "$work/one.json" 2> "$work/err"; then echo "merge-sweep replaced its input"; exit 1; fi
grep -q "is an input" "$work/err"
cmp -s "$work/one.json" "$work/one.keep" || { echo "merge-sweep changed its input"; exit 1; }
cp "$work/short.yaml" "$work/short.keep"
start=$(date +%s)
if "$cg" simulate "$work/short.yaml" --sweep 3 --records "$work/short.yaml" 2> "$work/err"; then echo "a sweep replaced its scenario"; exit 1; fi
grep -q "is an input" "$work/err"
cmp -s "$work/short.yaml" "$work/short.keep" || { echo "the sweep changed its scenario"; exit 1; }
test $(( $(date +%s) - start )) -lt 20 || { echo "the sweep ran before refusing its --records"; exit 1; }
echo "ok"
