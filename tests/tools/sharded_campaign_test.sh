#!/usr/bin/env bash
# A campaign over two scene families run as 2 shards through GNU parallel (scripts/campaign) and
# merged gives the table of the same campaign run in one process; one shard alone merges only
# with --partial; a scenario-only option on a family file is refused.
#   sharded_campaign_test.sh CRANEGUARD SOURCE_DIR
set -euo pipefail
cg=$1 src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# Two bundled families with short time limits: the test is of the bookkeeping, not of the runs.
for f in boxes poles; do
  sed -e 's/time_limit: 60/time_limit: 2/' -e "s|base: \.\./|base: $src/scenarios/|" "$src/scenarios/families/$f.yaml" > "$work/$f.yaml"
done
"$cg" campaign "$work/boxes.yaml" "$work/poles.yaml" --runs 3 --records "$work/one.json" --json > "$work/one_table.json"
CRANEGUARD=$cg JOBS=2 "$src/scripts/campaign" 3 "$work/shards" "$work/boxes.yaml" "$work/poles.yaml" > "$work/table.txt"
grep -q "| boxes | 3 |" "$work/table.txt"
grep -q "| poles | 3 |" "$work/table.txt"
/usr/bin/python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
one = json.load(open(f"{w}/one_table.json"))
sharded = json.load(open(f"{w}/shards/table.json"))
def untimed(table):
    for v in table["variants"]:
        v.pop("query_us", None)
    return table
assert one["kind"] == "campaign", one
assert untimed(one) == untimed(sharded), f"sharded table differs:\n{one}\n{sharded}"
assert [v["name"] for v in one["variants"]] == ["boxes", "poles"], one
assert all(v["runs"] == 3 for v in one["variants"]), one
for v in one["variants"]:
    assert v["goals"] >= 3 and v["goals_reached"] <= v["goals"], v
print("sharded == unsharded:", json.dumps(untimed(sharded)["variants"]))
PY
# One shard alone is refused, unless --partial asks for the table of the runs present.
if "$cg" merge-sweep "$work/shards/shard-1-of-2.json" > /dev/null 2> "$work/err"; then echo "merged one shard of two"; exit 1; fi
grep -q "a shard is missing" "$work/err"
"$cg" merge-sweep "$work/shards/shard-1-of-2.json" --partial > "$work/partial.txt" 2> "$work/err"
grep -q "partial: 4 of 6 runs present" "$work/err"
grep -q "| boxes | 2 |" "$work/partial.txt"
if "$cg" simulate "$work/boxes.yaml" 2> "$work/err"; then echo "simulate ran a family file"; exit 1; fi
grep -q "craneguard campaign" "$work/err"
echo "ok"
