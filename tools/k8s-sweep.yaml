# A sweep as a Kubernetes Indexed Job, then one merge (docs/cluster.md).
#
#   kubectl apply -f tools/k8s-sweep.yaml
#
# What the sweep is: the ConfigMap `wirecal-sweep` below. SWEEP_ID names the sweep and its
# folder on the volume, /sweep/SWEEP_ID/ (parts/, logs/, merged/): give every
# new sweep a new one. SHARDS must equal the shard Job's `completions` (and is
# best its `parallelism`). RUN_OPTIONS are `wirecal run` options, one argument
# a line; with `--check` among them the merge checks the expectations too.
#
# The shard Job runs SHARDS pods, JOB_COMPLETION_INDEX 0..SHARDS-1; pod K-1 runs
# `wirecal run SCENARIO --shard K/SHARDS --sweep-id SWEEP_ID --out /sweep/SWEEP_ID/parts`
# and appends its output to /sweep/SWEEP_ID/logs/shard-K.log (the pods and
# their `kubectl logs` go with the Jobs, ttlSecondsAfterFinished after they end).
# A shard that fails is retried once (backoffLimitPerIndex); when its last try
# fails, it leaves shard-K-of-SHARDS.failed beside the parts. The merge Job
# waits until every shard has its file or has failed, then runs
# `wirecal merge /sweep/SWEEP_ID/parts --sweep-id SWEEP_ID --out /sweep/SWEEP_ID/merged`:
# the same report as one process running the whole sweep, or (exit non-zero) the
# missing shards named, with their logs' ends. A sweep already merged is never
# run or merged again under its id.
#
# Resubmit failed shards: `kubectl delete job wirecal-sweep wirecal-merge`, then
# apply the file again with the same SWEEP_ID; shards whose file is there already
# are not run again (`wirecal run --resume`), the others are, and a new merge follows.
#
# Replace the image with one holding `wirecal` on PATH and the scenario (e.g. a
# Dockerfile that copies target/release/wirecal and scenarios/ in), and give the
# claim a storage class whose volumes every node mounts (ReadWriteMany). Each
# shard's trials run in parallel on the CPUs it requests (RAYON_NUM_THREADS).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: wirecal-sweep
spec:
  accessModes: [ReadWriteMany]
  # storageClassName: nfs-client    # one of `kubectl get storageclass` that offers ReadWriteMany
  resources:
    requests:
      storage: 1Gi
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: wirecal-sweep
data:
  SWEEP_ID: figure10-1
  SCENARIO: /scenarios/figure10.toml
  SHARDS: "8"
  RUN_OPTIONS: |
    --check
  # The shards' retries: the shard Job's backoffLimitPerIndex.
  RETRIES: "1"
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: wirecal-sweep-scripts
data:
  # Exit 2 (bad input: wirecal's, or a sweep id already merged; a retry would
  # fail the same) fails the index at once (the shard Job's podFailurePolicy);
  # other failures are tried again.
  shard.sh: |
    set -eu
    k=$((JOB_COMPLETION_INDEX + 1))
    dir=${SWEEP_ROOT:-/sweep}/$SWEEP_ID
    mkdir -p "$dir/parts" "$dir/logs"
    log=$dir/logs/shard-$k.log
    say() { echo "wirecal-sweep: $*" | tee -a "$log" >&2; }
    if [ -e "$dir/merged" ]; then
      say "sweep $SWEEP_ID is already merged into $dir/merged: a new sweep needs a new SWEEP_ID"
      echo 2 > "$dir/parts/shard-$k-of-$SHARDS.failed"
      exit 2
    fi
    say "shard $k of $SHARDS of sweep $SWEEP_ID, pod ${HOSTNAME:-?}, try $((${FAILURES:-0} + 1)) of $((RETRIES + 1)), $(date -u +%Y-%m-%dT%H:%M:%SZ)"
    rm -f "$dir/parts/shard-$k-of-$SHARDS.failed"
    # RUN_OPTIONS: one argument a line.
    set -f
    IFS='
    '
    set -- $RUN_OPTIONS
    unset IFS
    set +f
    rc=$dir/logs/.shard-$k.rc.${HOSTNAME:-$$}
    rm -f "$rc"
    { wirecal run "$SCENARIO" "$@" --shard "$k/$SHARDS" --sweep-id "$SWEEP_ID" \
        --out "$dir/parts" --resume 2>&1 || echo $? > "$rc"; } | tee -a "$log"
    status=0
    [ ! -f "$rc" ] || { status=$(cat "$rc"); rm -f "$rc"; }
    if [ "$status" -ne 0 ] && { [ "$status" -eq 2 ] || [ "${FAILURES:-0}" -ge "$RETRIES" ]; }; then
      say "shard $k failed on its last try (exit $status)"
      echo "$status" > "$dir/parts/shard-$k-of-$SHARDS.failed"
    fi
    exit "$status"
  merge.sh: |
    set -eu
    dir=${SWEEP_ROOT:-/sweep}/$SWEEP_ID
    mkdir -p "$dir/logs"
    log=$dir/logs/merge.log
    say() { echo "wirecal-merge: $*" | tee -a "$log" >&2; }
    if [ -e "$dir/merged" ]; then
      say "sweep $SWEEP_ID is already merged into $dir/merged: a new sweep needs a new SWEEP_ID"
      exit 2
    fi
    say "waiting for the $SHARDS shards of sweep $SWEEP_ID in $dir/parts, $(date -u +%Y-%m-%dT%H:%M:%SZ)"
    # Every shard has its file or has failed on its last try.
    while :; do
      have=0 failed=
      k=1
      while [ "$k" -le "$SHARDS" ]; do
        if [ -f "$dir/parts/shard-$k-of-$SHARDS.json" ]; then have=$((have + 1))
        elif [ -f "$dir/parts/shard-$k-of-$SHARDS.failed" ]; then failed="$failed $k"
        fi
        k=$((k + 1))
      done
      [ $((have + $(echo $failed | wc -w))) -lt "$SHARDS" ] || break
      sleep "${POLL_SECONDS:-10}"
    done
    check=
    ! printf '%s\n' "$RUN_OPTIONS" | grep -qx -- --check || check=--check
    rc=$dir/logs/.merge.rc.${HOSTNAME:-$$}
    rm -f "$rc"
    { wirecal merge "$dir/parts" --sweep-id "$SWEEP_ID" --out "$dir/merged" $check 2>&1 || echo $? > "$rc"; } | tee -a "$log"
    status=0
    [ ! -f "$rc" ] || { status=$(cat "$rc"); rm -f "$rc"; }
    # A failure reported is consumed: a later apply of this sweep waits for its own.
    for k in $failed; do
      marker=$dir/parts/shard-$k-of-$SHARDS.failed
      say "shard $k failed (exit $(cat "$marker")); $dir/logs/shard-$k.log ends:"
      tail -n 4 "$dir/logs/shard-$k.log" | sed 's/^/    /' | tee -a "$log" >&2
      mv "$marker" "$marker.reported"
    done
    [ -z "$failed" ] || say "resubmit them: kubectl delete job wirecal-sweep wirecal-merge, then apply the file again with SWEEP_ID $SWEEP_ID"
    exit "$status"
---
apiVersion: batch/v1
kind: Job
metadata:
  name: wirecal-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 1
  podFailurePolicy:
    rules:
      # An evicted pod or a lost node is no failure of the shard's.
      - action: Ignore
        onPodConditions: [{type: DisruptionTarget, status: "True"}]
      - action: FailIndex
        onExitCodes: {containerName: shard, operator: In, values: [2]}
        # (empty: the rule is on exit codes; Kubernetes 1.28's schema asks for the key)
        onPodConditions: []
  # The Job and its pods are deleted a day after it ends; the logs stay on the volume.
  ttlSecondsAfterFinished: 86400
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/wirecal:latest
          command: ["sh", "/wirecal/shard.sh"]
          envFrom:
            - configMapRef: {name: wirecal-sweep}
          env:
            - name: FAILURES
              valueFrom:
                fieldRef: {fieldPath: "metadata.annotations['batch.kubernetes.io/job-index-failure-count']"}
            - name: RAYON_NUM_THREADS
              valueFrom:
                resourceFieldRef: {containerName: shard, resource: requests.cpu}
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: sweep, mountPath: /sweep}
            - {name: scripts, mountPath: /wirecal}
      volumes:
        - name: sweep
          persistentVolumeClaim: {claimName: wirecal-sweep}
        - name: scripts
          configMap: {name: wirecal-sweep-scripts, items: [{key: shard.sh, path: shard.sh}]}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: wirecal-merge
spec:
  # A merge that fails on the shards' account fails for good; one evicted or
  # on a failed node is tried again.
  backoffLimit: 2
  podFailurePolicy:
    rules:
      - action: Ignore
        onPodConditions: [{type: DisruptionTarget, status: "True"}]
      - action: FailJob
        onExitCodes: {containerName: merge, operator: NotIn, values: [0]}
        onPodConditions: []
  # A shard lost without a word (its node gone on the last try) would leave
  # the merge waiting: give up after a day.
  activeDeadlineSeconds: 86400
  ttlSecondsAfterFinished: 86400
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.com/wirecal:latest
          command: ["sh", "/wirecal/merge.sh"]
          envFrom:
            - configMapRef: {name: wirecal-sweep}
          resources:
            requests: {cpu: 250m, memory: 512Mi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: sweep, mountPath: /sweep}
            - {name: scripts, mountPath: /wirecal}
      volumes:
        - name: sweep
          persistentVolumeClaim: {claimName: wirecal-sweep}
        - name: scripts
          configMap: {name: wirecal-sweep-scripts, items: [{key: merge.sh, path: merge.sh}]}
