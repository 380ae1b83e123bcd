# A sweep as a Kubernetes Indexed Job, then one merge.
#
#   kubectl apply -f tools/k8s-sweep.yaml            # the shards and the merge job
#
# The first Job runs 8 pods, JOB_COMPLETION_INDEX 0..7; each runs one shard
# (`wirecal run … --shard env/8`: the index from the variable, the count from
# the flag, as a Job does not tell its pods its `completions`) into the shared
# volume's parts/. The second Job waits until all 8 shard files are there and
# merges them into merged/ (`wirecal merge`: the same report as one process
# running the whole sweep). Change the count in all three places (completions,
# env/8, SHARDS) together.
#
# Replace the image with one holding the wirecal binary and the scenario
# (e.g. a Dockerfile that copies target/release/wirecal and scenarios/ in), and
# the claim with a ReadWriteMany volume every node mounts. Each pod's trials
# run in parallel on its CPUs (rayon): size `resources` to match.
apiVersion: batch/v1
kind: Job
metadata:
  name: wirecal-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/wirecal:latest
          command: ["wirecal", "run", "/scenarios/figure10.toml", "--shard", "env/8", "--out", "/sweep/parts"]
          resources:
            requests: {cpu: "2", memory: 1Gi}
          volumeMounts:
            - {name: sweep, mountPath: /sweep}
      volumes:
        - name: sweep
          persistentVolumeClaim: {claimName: wirecal-sweep}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: wirecal-merge
spec:
  backoffLimit: 2
  # A shard that fails for good leaves the merge waiting: give up after a day.
  activeDeadlineSeconds: 86400
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.com/wirecal:latest
          env:
            - {name: SHARDS, value: "8"}
          command:
            - sh
            - -c
            - |
              until [ "$(ls /sweep/parts/shard-*-of-"$SHARDS".json 2>/dev/null | wc -l)" -eq "$SHARDS" ]; do sleep 10; done
              exec wirecal merge /sweep/parts --out /sweep/merged
          volumeMounts:
            - {name: sweep, mountPath: /sweep}
      volumes:
        - name: sweep
          persistentVolumeClaim: {claimName: wirecal-sweep}
