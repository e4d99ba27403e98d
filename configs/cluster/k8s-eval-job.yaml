# `lure eval nav` as a Kubernetes indexed Job: each pod evaluates one shard (--shard-from-env reads
# JOB_COMPLETION_INDEX and LURE_SHARDS, which must equal `completions`) into its own partial report on a shared
# volume; then `lure report merge /results/part-*.json --out /results/eval.json` (a pod on the same volume).
# The image must hold the lure binary; the data set, the policy and the results sit on the volume.
apiVersion: batch/v1
kind: Job
metadata:
  name: lure-eval
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2   # a failed shard is retried on its own
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: lure
          image: lure:latest            # your image with the binary at /usr/local/bin/lure
          workingDir: /work
          env:
            - name: LURE_SHARDS
              value: "8"                # = completions
            - name: RAYON_NUM_THREADS
              value: "4"
          command: ["sh", "-c"]
          args:
            - lure eval nav --policy shipped --data data/sessions --shard-from-env
              --partial /results/part-$JOB_COMPLETION_INDEX.json
          resources:
            requests: { cpu: "4" }
          volumeMounts:
            - { name: work, mountPath: /work }
            - { name: results, mountPath: /results }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: lure-work }
        - name: results
          persistentVolumeClaim: { claimName: lure-results }
