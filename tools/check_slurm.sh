#!/usr/bin/env bash
# CI on a real Slurm (.ci/run): tools/slurm-sweep.sh end to end on a
# single-node cluster on localhost (tools/slurm-local.sh, which installs
# Debian's Slurm when missing), every daemon it started stopped at the end.
#
#   tools/check_slurm.sh BIN_DIR SCRATCH ONE
#
# BIN_DIR holds `wirecal`; ONE is `wirecal run scenarios/figure10.toml --quick
# --check --out ONE`, already run. Checks: a shard count past MaxArraySize is
# refused before anything exists; the --quick sweep in 4 shards, submitted from
# a folder deleted at once, merges byte for byte as ONE, its tasks one at a time
# on the 2-CPU node with the resources asked for and their logs in OUT/logs;
# a second sweep into the same OUT is refused; in a second sweep a shard made
# to fail and one cancelled make the merge fail naming both, `--only` mends
# them, and the merge's missed expectation (`--check`) ends its job with exit 1 (a
# missing shard, an input error, exits 2).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
(( $# == 3 )) || { echo "usage: $0 BIN_DIR SCRATCH ONE" >&2; exit 2; }
bin=$(realpath "$1") scratch=$(realpath "$2") one=$(realpath "$3")
root=$(realpath "$here/..")
fail() { echo "check_slurm: $*" >&2; exit 1; }
cluster=$scratch/slurm
start=$SECONDS
eval "$("$here/slurm-local.sh" up "$cluster")"
trap '"$here/slurm-local.sh" down "$cluster"' EXIT
echo "check_slurm: a single-node Slurm up in $(( SECONDS - start )) s ($cluster)" >&2
export WIRECAL=$bin/wirecal
sweep() { "$here/slurm-sweep.sh" --time 0:10:00 --mem 1G "$@"; }
# The job's state once it has ended: `JobState=… ExitCode=…`.
ended() {
  for _ in $(seq 1200); do
    [[ -z $(squeue --noheader --jobs="$1" 2>/dev/null) ]] && break
    sleep 0.2
  done
  scontrol -o show job "$1" | grep -o 'JobState=[^ ]*\|ExitCode=[^ ]*' | tr '\n' ' ' | sed 's/ $//'
}
same() { # the one process's files against a merge
  for f in report.json report.md expectations.txt e_spos.svg; do
    cmp -s "$1/$f" "$2/$f" || fail "$2/$f differs from $1/$f"
  done
}
figure10=$root/scenarios/figure10.toml

# Refused before anything is created: 2000 shards past MaxArraySize (1001).
if said=$(sweep "$figure10" "$scratch/slurm-2000" 2000 --quick 2>&1); then fail "2000 shards were submitted"; fi
[[ $said == *"MaxArraySize = 1001"* && ! -e $scratch/slurm-2000 ]] || fail "2000 shards: $said"

# The sweep, submitted from a folder that is gone before its tasks start.
out=$scratch/slurm-sweep
mkdir "$scratch/submit"
said=$(cd "$scratch/submit" && sweep "$figure10" "$out" 4 --quick --check)
rm -r "$scratch/submit"
read -r array merge < <(sed -n 's/.*array job \([0-9]*\).* merge job \([0-9]*\).*/\1 \2/p' <<< "$said")
state=$(ended "$merge")
[[ $state == "JobState=COMPLETED ExitCode=0:0" ]] || fail "merge job $merge: $state; $(cat "$out/logs/merge.log")"
same "$one" "$out/merged"
for k in 1 2 3 4; do [[ -s $out/logs/shard-$k.log ]] || fail "no $out/logs/shard-$k.log"; done
# Each task as asked (2 CPUs, 10 minutes, requeued on a node failure), one at a time.
scontrol -o show job "$array" | python3 -c '
import sys, datetime
tasks = [dict(f.split("=", 1) for f in line.split() if "=" in f) for line in sys.stdin]
assert len(tasks) == 4, f"{len(tasks)} task records"
for t in tasks:
    for key, want in [("NumCPUs", "2"), ("TimeLimit", "00:10:00"), ("Requeue", "1"), ("JobState", "COMPLETED")]:
        assert t[key] == want, "task %s: %s=%s, expected %s" % (t["ArrayTaskId"], key, t[key], want)
when = lambda s: datetime.datetime.fromisoformat(s)
spans = sorted((when(t["StartTime"]), when(t["EndTime"])) for t in tasks)
for (_, end), (start, _) in zip(spans, spans[1:]):
    assert start >= end, f"two tasks ran at once on the 2-CPU node: {spans}"
' || fail "the array's tasks (above)"
# A second sweep into the same folder: refused, nothing queued.
if said=$(sweep "$figure10" "$out" 2 --quick 2>&1); then fail "a second sweep into $out was submitted"; fi
[[ $said == *"already holds a sweep"* ]] || fail "second sweep: $said"
echo "check_slurm: 4 shards on Slurm merge as one process ($(( SECONDS - start )) s)" >&2

# A shard made to fail (shard 2), one cancelled before it starts (shard 4),
# and a missed expectation (--check): 7 trials, one a configuration.
options=(--quick --check --set sweep.quick_trials=1
  --set 'expect=[{ index = "E_Spos", config = { asset = "isotropic", compensation = "bench" }, max = 1e-6 }]')
"$WIRECAL" run "$figure10" "${options[@]}" --out "$scratch/slurm-one" > /dev/null 2>&1 && fail "the impossible expectation was met"
flaky=$scratch/flaky-wirecal
cat > "$flaky" <<EOF
#!/usr/bin/env bash
for a in "\$@"; do [[ \$a == 2/4 && -e $scratch/fail ]] && { echo "shard 2 made to fail" >&2; exit 1; }; done
exec $WIRECAL "\$@"
EOF
chmod +x "$flaky"
touch "$scratch/fail"
out=$scratch/slurm-fail
said=$(WIRECAL=$flaky sweep "$figure10" "$out" 4 "${options[@]}")
read -r array merge < <(sed -n 's/.*array job \([0-9]*\).* merge job \([0-9]*\).*/\1 \2/p' <<< "$said")
scancel "${array}_4"
state=$(ended "$merge")
[[ $state == "JobState=FAILED ExitCode=2:0" ]] || fail "merge job $merge with shards failed: $state"
log=$(cat "$out/logs/merge.log")
for want in "shards 2 and 4 of 4 are missing" "shard 2 made to fail" "shard 4, task ${array}_4" "--only 2,4 $out"; do
  [[ $log == *"$want"* ]] || fail "the merge's log does not say '$want':
$log"
done
rm "$scratch/fail"
said=$(sweep --only 2,4 "$out")
read -r _ merge < <(sed -n 's/.*array job \([0-9]*\).* merge job \([0-9]*\).*/\1 \2/p' <<< "$said")
state=$(ended "$merge")
[[ $state == "JobState=FAILED ExitCode=1:0" ]] || fail "merge job $merge after --only: $state; $(tail -n 5 "$out/logs/merge.log")"
same "$scratch/slurm-one" "$out/merged"
grep -q MISSED "$out/merged/expectations.txt" || fail "no missed expectation in $out/merged/expectations.txt"
echo "check_slurm: a failed and a cancelled shard fail the merge, --only mends them, a missed expectation ends it with exit 1 ($(( SECONDS - start )) s)" >&2
