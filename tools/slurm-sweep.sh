#!/usr/bin/env bash
# A sweep as a Slurm job array, then one merge (docs/cluster.md).
#
#   tools/slurm-sweep.sh [OPTIONS] SCENARIO OUT SHARDS [wirecal run options…]
#   tools/slurm-sweep.sh [OPTIONS] --only K[,K…] OUT      # resubmit shards of OUT's sweep
#
# Submits SHARDS array tasks (indices 1..SHARDS), task K running
# `wirecal run SCENARIO --shard K/SHARDS --sweep-id ID --out OUT/parts`, and a
# merge job that starts when every task has ended, whatever its state
# (`afterany`), and runs `wirecal merge OUT/parts --sweep-id ID --out OUT/merged`
# (with `--check` when the run options have it): the same report as one process
# running the whole sweep, or an error naming each missing shard with the end
# of its log and the command that resubmits it. The merge job fails whenever
# the merge does, with its exit code (1: an expectation missed; 2: shards
# missing or not adding up).
#
# OUT holds one sweep: OUT/sweep.env (its id, scenario, shard count, options),
# OUT/parts (the shard files), OUT/logs (shard-K.log, merge.log, each task's
# attempts appended; `jobs`, the sweep's array jobs) and OUT/merged. A new sweep into an OUT that holds one is
# refused; `--only` resubmits shards of the sweep OUT holds, with a new merge.
# OUT, the scenario, its assets and the binary must be on a file system every
# node sees, and stay there until the merge has run.
#
# Options (before SCENARIO; sbatch's own SBATCH_PARTITION, SBATCH_ACCOUNT,
# SBATCH_QOS… environment variables apply too):
#   --cpus-per-task N   CPUs of each shard, its trials' threads (default 2)
#   --mem SIZE          memory of each shard and of the merge (default 2G)
#   --time LIMIT        time limit of each shard (default 1:00:00; the merge 0:30:00)
#   --no-requeue        do not requeue a shard Slurm preempts or whose node fails
#   --only K[,K…]       resubmit these shards of OUT's sweep (e.g. --only 2,5)
#
# WIRECAL names the binary (default: `wirecal` on PATH), resolved once at
# submission. Before anything is created or queued, the shard count is checked
# against the cluster's MaxArraySize and the sweep's trials, and the scenario
# and options by `wirecal run --dry-run`.
#
# Run under Slurm by the jobs it submits, the script is the task itself:
# WIRECAL_SWEEP_STEP=shard runs one shard of OUT's sweep, =merge merges.
set -euo pipefail
me=slurm-sweep.sh
die() { echo "$me: $*" >&2; exit 2; }
usage="usage: $0 [--cpus-per-task N] [--mem SIZE] [--time LIMIT] [--no-requeue] SCENARIO OUT SHARDS [wirecal run options…]
       $0 [--cpus-per-task N] [--mem SIZE] [--time LIMIT] [--no-requeue] --only K[,K…] OUT"

# The file name a shard writes (wirecal's study::shards::file_name).
shard_file() { echo "shard-$1-of-$2.json"; }

# Whether shard $1 is in an --array spec $2 (e.g. 1-8 or 2,5).
in_spec() {
  local p
  local -a ps
  IFS=, read -r -a ps <<< "$2"
  for p in "${ps[@]}"; do
    if [[ $p == *-* ]]; then (( $1 >= ${p%-*} && $1 <= ${p#*-} )) && return 0
    else (( $1 == p )) && return 0; fi
  done
  return 1
}

# What Slurm still knows of shard $1's last task (OUT/logs/jobs lists the
# sweep's arrays, oldest first): ", task 20_3: JobState=… Reason=… ExitCode=…".
task_state() {
  local id spec task
  [[ -f $out/logs/jobs ]] || return 0
  while read -r id spec; do in_spec "$1" "$spec" && task=${id}_$1; done < "$out/logs/jobs"
  [[ -n ${task:-} ]] || return 0
  local said
  said=$(scontrol -o show job "$task" 2>/dev/null | grep -o 'JobState=[^ ]*\|Reason=[^ ]*\|ExitCode=[^ ]*' | tr '\n' ' ')
  echo ", task $task${said:+: ${said% }}"
}

# What OUT/sweep.env holds (sourced at the top level: its `declare`s are global).
no_sweep() { echo "$me: $1/sweep.env is missing: expected the OUT of a sweep submitted before" >&2; exit 2; }

case ${WIRECAL_SWEEP_STEP:-submit} in
  shard)
    (( $# == 1 )) || die "a shard task takes OUT alone"
    [[ -f $1/sweep.env ]] || no_sweep "$1"
    source "$1/sweep.env"
    k=${SLURM_ARRAY_TASK_ID:?"$me: SLURM_ARRAY_TASK_ID is not set: expected a task of the sweep's array"}
    echo "$me: shard $k of $shards of sweep $sweep_id, job ${SLURM_ARRAY_JOB_ID:-?}_$k on $(hostname), $(date -u +%FT%TZ)" >&2
    # The trials' threads: the CPUs Slurm gave the task, not the node's.
    [[ -z ${SLURM_CPUS_PER_TASK:-} ]] || export RAYON_NUM_THREADS=$SLURM_CPUS_PER_TASK
    exec "$wirecal" run "$scenario" "${run_options[@]}" --shard "$k/$shards" --sweep-id "$sweep_id" --out "$out/parts" ;;
  merge)
    (( $# == 1 )) || die "a merge job takes OUT alone"
    [[ -f $1/sweep.env ]] || no_sweep "$1"
    source "$1/sweep.env"
    echo "$me: merge of sweep $sweep_id ($shards shards), job ${SLURM_JOB_ID:-?} on $(hostname), $(date -u +%FT%TZ)" >&2
    status=0
    "$wirecal" merge "$out/parts" --sweep-id "$sweep_id" --out "$out/merged" ${check:+--check} || status=$?
    if (( status != 0 )); then
      missing=()
      for (( k = 1; k <= shards; k++ )); do
        [[ -f $out/parts/$(shard_file "$k" "$shards") ]] || missing+=("$k")
      done
      if (( ${#missing[@]} )); then
        echo "$me: ${#missing[@]} of $shards shards wrote no shard file:" >&2
        for k in "${missing[@]:0:20}"; do
          log=$out/logs/shard-$k.log
          echo "  shard $k$(task_state "$k"):" >&2
          if [[ -s $log ]]; then
            echo "    $log ends:" >&2
            tail -n 4 "$log" | sed 's/^/      /' >&2
          else
            echo "    no log at $log: the task never started" >&2
          fi
        done
        (( ${#missing[@]} <= 20 )) || echo "  … and $(( ${#missing[@]} - 20 )) more" >&2
        list=$(IFS=,; echo "${missing[*]}")
        echo "$me: resubmit them into this sweep with: $script --only $list $out" >&2
      fi
    fi
    exit "$status" ;;
  submit) ;;
  *) die "WIRECAL_SWEEP_STEP must be shard, merge or unset, found '$WIRECAL_SWEEP_STEP'" ;;
esac

cpus=2 mem=2G time=1:00:00 requeue=(--requeue) only=
while (( $# )); do
  case $1 in
    --cpus-per-task) cpus=${2:?"$me: --cpus-per-task needs a count"}; shift 2 ;;
    --mem) mem=${2:?"$me: --mem needs a size, e.g. 2G"}; shift 2 ;;
    --time) time=${2:?"$me: --time needs a limit, e.g. 1:00:00"}; shift 2 ;;
    --no-requeue) requeue=(); shift ;;
    --only) only=${2:?"$me: --only needs shard numbers, e.g. 2,5"}; shift 2 ;;
    --cpus-per-task=*|--mem=*|--time=*|--only=*) set -- "${1%%=*}" "${1#*=}" "${@:2}" ;;
    -h|--help) echo "$usage"; exit 0 ;;
    --) shift; break ;;
    -*) die "unknown option '$1' before SCENARIO (wirecal run options go after SHARDS)
$usage" ;;
    *) break ;;
  esac
done
[[ $cpus =~ ^[1-9][0-9]*$ ]] || die "--cpus-per-task must be a whole number ≥ 1, found '$cpus'"

command -v sbatch >/dev/null && command -v scontrol >/dev/null ||
  die "sbatch and scontrol are not on PATH: expected a Slurm client"
# The largest array index the cluster takes is MaxArraySize - 1.
max_index=$(( $(scontrol show config | sed -n 's/^MaxArraySize *= *\([0-9]*\).*/\1/p') - 1 ))
(( max_index >= 1 )) || die "could not read MaxArraySize from 'scontrol show config'"

if [[ -n $only ]]; then
  (( $# == 1 )) || die "with --only, give OUT alone: the scenario, shard count and options are those OUT/sweep.env holds
$usage"
  out=$(realpath -m "$1")
  [[ -f $out/sweep.env ]] || die "$out holds no sweep (no sweep.env): expected the OUT of a sweep submitted before"
  source "$out/sweep.env"
  [[ $only =~ ^[1-9][0-9]*(,[1-9][0-9]*)*$ ]] || die "--only expects shard numbers separated by commas, e.g. 2,5; found '$only'"
  IFS=, read -r -a again <<< "$only"
  for k in "${again[@]}"; do
    (( k <= shards )) || die "--only $only: the sweep has $shards shards; expected numbers from 1 to $shards"
    (( k <= max_index )) || die "--only $only: the cluster's largest array index is $max_index (MaxArraySize)"
  done
  array=$only
  # What changed since the sweep was submitted (the binary, an asset) is checked again.
  "$wirecal" run "$scenario" "${run_options[@]}" --shard "1/$shards" --sweep-id "$sweep_id" --dry-run > /dev/null ||
    die "the sweep's scenario and options no longer check (above); nothing resubmitted"
else
  (( $# >= 3 )) || die "$usage"
  scenario=$1 out=$2 shards=$3
  shift 3
  run_options=("$@")
  [[ $shards =~ ^[1-9][0-9]*$ ]] || die "SHARDS must be a whole number ≥ 1, found '$shards'"
  (( shards <= max_index )) || die "SHARDS = $shards, but this cluster's job arrays end at index $max_index (MaxArraySize = $(( max_index + 1 ))): expected at most $max_index shards; nothing submitted"
  for o in "${run_options[@]}"; do
    case $o in
      --out|--out=*|--shard|--shard=*|--sweep-id|--sweep-id=*) die "the script sets $o itself: leave it out of the run options" ;;
      --cpus-per-task|--mem|--time|--no-requeue|--only|--cpus-per-task=*|--mem=*|--time=*|--only=*)
        die "$o is this script's option: put it before SCENARIO" ;;
    esac
  done
  wirecal=$(command -v "${WIRECAL:-wirecal}") ||
    die "the wirecal binary '${WIRECAL:-wirecal}' is not found: set WIRECAL to its path"
  wirecal=$(realpath "$wirecal")
  [[ -f $scenario ]] || die "the scenario $scenario is not a file"
  scenario=$(realpath "$scenario") out=$(realpath -m "$out")
  script=$(realpath "$0")
  check=
  for o in "${run_options[@]}"; do [[ $o == --check ]] && check=1; done
  sweep_id=$(date -u +%Y%m%dT%H%M%SZ)-$(od -An -N4 -tx4 /dev/urandom | tr -d ' ')
  for f in sweep.env parts logs merged; do
    [[ ! -e $out/$f ]] || die "$out already holds a sweep ($out/$f): a new sweep needs a new OUT (or resubmit shards of that one with --only)"
  done
  "$wirecal" run "$scenario" "${run_options[@]}" --shard "1/$shards" --sweep-id "$sweep_id" --dry-run > /dev/null ||
    die "the scenario or the run options do not check (above); nothing submitted"
  mkdir -p "$out/parts" "$out/logs"
  declare -p sweep_id scenario out shards wirecal script check run_options > "$out/.sweep.env.part"
  mv "$out/.sweep.env.part" "$out/sweep.env"
  array=1-$shards
fi

# Every job works in OUT (which exists), never in the submit folder, and logs into OUT/logs.
common=(--parsable --chdir="$out" --open-mode=append --mem="$mem" "${requeue[@]}")
after=
if [[ -n $only ]]; then
  # A merge still waiting is replaced by this one, which also waits for any
  # task of the sweep still queued or running.
  scancel --name="wirecal-merge-$sweep_id" --state=PENDING 2>/dev/null || true
  for j in $(squeue --noheader --name="wirecal-sweep-$sweep_id" --format=%F 2>/dev/null | sort -u); do after+=:$j; done
fi
array_job=$(sbatch "${common[@]}" --job-name="wirecal-sweep-$sweep_id" --array="$array" \
  --cpus-per-task="$cpus" --time="$time" --output="$out/logs/shard-%a.log" \
  --export=ALL,WIRECAL_SWEEP_STEP=shard "$script" "$out")
array_job=${array_job%%;*}
echo "$array_job $array" >> "$out/logs/jobs"
if ! merge_job=$(sbatch "${common[@]}" --job-name="wirecal-merge-$sweep_id" \
    --dependency="afterany:$array_job$after" --kill-on-invalid-dep=yes \
    --cpus-per-task=1 --time=0:30:00 --output="$out/logs/merge.log" \
    --export=ALL,WIRECAL_SWEEP_STEP=merge "$script" "$out"); then
  scancel "$array_job" || true
  die "the merge job was not accepted (above); the array job $array_job is cancelled"
fi
merge_job=${merge_job%%;*}
echo "sweep $sweep_id: array job $array_job (shards $array of $shards, logs $out/logs/shard-K.log) and merge job $merge_job (after all of them; log $out/logs/merge.log): the report goes to $out/merged"
