#!/usr/bin/env bash
# Split one `verify` run over a Slurm job array, then merge the parts into the report.
#
#   mkdir -p parts && sbatch --export=ALL,MODEL=models/x4-augmented.toml scripts/slurm-verify.sh
#   (without MODEL: the paper; EXTRA="--quick --seed 3" passes further options to every task)
#
# Task K of the array (K = 0..N-1) computes the cells i with i mod N = K of every sweep and
# writes parts/shard-K-of-N.json; a dependent job then runs `verify merge`, which checks that
# the parts are the N shards of one run and writes the same results.json (byte for byte) and
# report as one unsplit run. N is the array size (--array=0-(N-1), SLURM_ARRAY_TASK_COUNT).
# Build once beforehand (`cargo build --release`) so that the tasks share the binary.
#SBATCH --job-name=nlcheck-shard
#SBATCH --array=0-15
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=parts/slurm-%A_%a.log
set -euo pipefail

SHARDS=${SLURM_ARRAY_TASK_COUNT:-16}      # the size of --array above (0-15: 16 shards)
VERIFY=${VERIFY:-target/release/verify}
PARTS=${PARTS:-parts}
OUT=${OUT:-reports}
SUBJECT=()                                 # empty: the paper
if [[ -n "${MODEL:-}" ]]; then SUBJECT=(--model "$MODEL"); fi

mkdir -p "$PARTS"
"$VERIFY" "${SUBJECT[@]}" ${EXTRA:-} --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" --out "$PARTS"

# Task 0 queues the merge, to run once every task of the array has succeeded (afterok on the
# whole array job). The options of the run travel inside the parts: merge takes none.
if [[ "${SLURM_ARRAY_TASK_ID}" == 0 ]]; then
  sbatch --dependency="afterok:${SLURM_ARRAY_JOB_ID}" --job-name=nlcheck-merge \
    --output="$PARTS/slurm-merge-%j.log" \
    --wrap="'$VERIFY' merge $PARTS/shard-*-of-${SHARDS}.json --out '$OUT'"
fi
