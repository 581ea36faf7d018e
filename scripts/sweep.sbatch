#!/usr/bin/env bash
# A sweep as a Slurm job array: one shard per array task, the same command scripts/sweep-parallel
# runs on one machine (scripts/sweep-shard), then one merge.
#
#   N=10000 SCENARIO=scenarios/paper.yaml OUT=$PWD/sweep sbatch --array=1-100 scripts/sweep.sbatch
#   # when every task has finished (or: sbatch --dependency=afterok:<array job id> --wrap "..."):
#   build/release/src/tools/craneguard merge-sweep $OUT/shard-*-of-100.json --csv $OUT/runs.csv | tee $OUT/table.txt
#
#   # a campaign over scene families (N members of each), the same way:
#   N=1000 SCENARIO="scenarios/families/boxes.yaml scenarios/families/poles.yaml" OUT=$PWD/campaign sbatch --array=1-100 scripts/sweep.sbatch
#
# K is the array's size (SLURM_ARRAY_TASK_COUNT); each task runs variations j with j mod K = i − 1.
# Extra simulate options go in SIMULATE_ARGS (e.g. "--seed 7 --sweep-backends eobb").
#SBATCH --job-name=craneguard-sweep
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --output=sweep-%A_%a.log
set -euo pipefail
: "${N:?set N, the number of variations}" "${SCENARIO:?set SCENARIO}" "${OUT:?set OUT, a shared folder}"
: "${SLURM_ARRAY_TASK_ID:?submit with sbatch --array=1-K}" "${SLURM_ARRAY_TASK_COUNT:?submit with sbatch --array=1-K}"
cd "${SLURM_SUBMIT_DIR:-.}"
# shellcheck disable=SC2086
exec scripts/sweep-shard "$SCENARIO" "$N" "$SLURM_ARRAY_TASK_ID" "$SLURM_ARRAY_TASK_COUNT" "$OUT" ${SIMULATE_ARGS:-}
