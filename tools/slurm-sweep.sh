#!/usr/bin/env bash
# A sweep as a Slurm job array, then one merge.
#
#   tools/slurm-sweep.sh SCENARIO OUT SHARDS [wirecal run options…]
#
# submits SHARDS array tasks, each `wirecal run SCENARIO --shard env --out
# OUT/parts` (the task's shard from SLURM_ARRAY_TASK_ID/_MIN/_COUNT), and a
# merge job that starts when all of them have succeeded and writes OUT/merged
# (`wirecal merge`; the same report as one process running the whole sweep).
# OUT must be on a file system every node sees. Each task is one process whose
# trials run in parallel on its CPUs (rayon): ask for them with
# SBATCH_CPUS_PER_TASK or your site's defaults; sbatch reads SBATCH_* options.
# WIRECAL names the binary (default: `wirecal` on PATH).
#
# Run under Slurm by the jobs it submits, the script is the task itself:
# WIRECAL_SWEEP_STEP=shard runs one shard, =merge merges.
#SBATCH --job-name=wirecal-sweep
#SBATCH --output=wirecal-sweep-%A_%a.log
set -euo pipefail
wirecal=${WIRECAL:-wirecal}
(( $# >= 3 )) || { echo "usage: $0 SCENARIO OUT SHARDS [wirecal run options…]" >&2; exit 2; }
scenario=$1 out=$2 shards=$3
shift 3
case ${WIRECAL_SWEEP_STEP:-submit} in
  shard)
    exec "$wirecal" run "$scenario" --shard env --out "$out/parts" "$@" ;;
  merge)
    exec "$wirecal" merge "$out/parts" --out "$out/merged" ;;
  submit)
    [[ $shards =~ ^[1-9][0-9]*$ ]] || { echo "$0: SHARDS must be a whole number ≥ 1, found '$shards'" >&2; exit 2; }
    script=$(realpath "$0")
    mkdir -p "$out/parts"
    array=$(WIRECAL_SWEEP_STEP=shard sbatch --parsable --export=ALL --array="1-$shards" \
      "$script" "$scenario" "$out" "$shards" "$@")
    merge=$(WIRECAL_SWEEP_STEP=merge sbatch --parsable --export=ALL --job-name=wirecal-merge \
      --output="$out/merge-%j.log" --dependency="afterok:${array%%;*}" \
      "$script" "$scenario" "$out" "$shards")
    echo "submitted array job $array ($shards shards) and merge job $merge: the report goes to $out/merged" ;;
  *)
    echo "$0: WIRECAL_SWEEP_STEP must be shard, merge or unset, found '$WIRECAL_SWEEP_STEP'" >&2; exit 2 ;;
esac
