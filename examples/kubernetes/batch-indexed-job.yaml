# A Kubernetes Indexed Job that runs one lscli batch manifest in 4 shards, one GPU each: the
# pod with completion index I runs `lscli batch /data/manifest.json --shard I/4`, the
# manifest's jobs I, I+4, I+8, ... (positions counted from 0). Keep `completions` and the N of
# --shard equal.
#
#   kubectl apply -f examples/kubernetes/batch-indexed-job.yaml
#
# Needs: an image with lscli and your GPUs' Vulkan driver (e.g. NVIDIA's container toolkit,
# which mounts the driver's Vulkan ICD), and a volume holding the manifest and its inputs;
# outputs and jobs reports are written there too. Relative paths in the manifest are relative
# to its folder.
#
# lscli's exit code decides what Kubernetes does with a failed shard: 2 (bad input: a missing
# file, a bad parameter) fails that index at once, 1 (a runtime failure) retries the pod up to
# backoffLimitPerIndex times, and --skip-existing makes a retry skip the jobs already done.
# (backoffLimitPerIndex and the FailIndex action need Kubernetes 1.29 or later; on older
# clusters drop both and set backoffLimit instead.)
apiVersion: batch/v1
kind: Job
metadata:
  name: linesweep-batch
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  podFailurePolicy:
    rules:
      - action: FailIndex
        onExitCodes:
          containerName: lscli
          operator: In
          values: [2]
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: lscli
          image: registry.example.invalid/linesweep/lscli:0.1.0
          command: ["sh", "-c"]
          args:
            - >-
              mkdir -p /data/reports &&
              exec lscli batch /data/manifest.json
              --shard "$JOB_COMPLETION_INDEX/4"
              --skip-existing
              --jobs-report "/data/reports/jobs-$JOB_COMPLETION_INDEX.json"
          resources:
            limits:
              nvidia.com/gpu: 1
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: linesweep-data
