#!/usr/bin/env bash
# Starts `craneguard serve` on a free port, runs the C and the C++ example against it, stops it.
set -euo pipefail
cli=$1 c_example=$2 cpp_example=$3 source=$4
log=$(mktemp)
# A generous deadline: a sanitized build on a busy machine is slow, and this tests the examples.
"$cli" serve "$source/configs/paper_server.yaml" --port 0 --query-deadline 10 >"$log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true; rm -f "$log"' EXIT
# Until it listens or dies: no count of tries (a TSan build at load 14 took over the 60 s such a
# count gave); CTest's timeout bounds the wait.
while :; do
  port=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$log")
  [ -n "$port" ] && break
  kill -0 $server 2>/dev/null || { cat "$log"; exit 1; }
  sleep 0.1
done
[ -n "$port" ] || { echo "the server did not start"; cat "$log"; exit 1; }
# A 20 s report timeout: this tests that the example works, not how fast a sanitized server
# answers (a query takes ~0.1-1 s under TSan).
out=$("$c_example" "$source/scenarios/paper.yaml" 127.0.0.1 "$port" "$source/configs/demo_keys/crane.key" 20)
echo "$out"
grep -q "over UDP: 26 pairs, status ok" <<<"$out"
out=$("$cpp_example" "127.0.0.1:$port" "$source/configs/demo_keys/crane.key" "$source/configs/demo_keys/scanner.key" \
  "$source/models/hiab_xs033/crane.urdf" 20)
echo "$out"
grep -q "queued for merging" <<<"$out"
