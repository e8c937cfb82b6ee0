# A Kubernetes Indexed Job over one job list: pod i runs shard i of SHARDS (= completions).
#   kubectl apply -f examples/batch/indexed-job.yaml
# The image is one with actiontransfer installed (scripts/setup, meson install) and this
# folder copied to /opt/actiontransfer/examples/batch; the job list, the target profiles, the
# motions and the outputs are on the volume at /work (paths in the list relative to it). A pod that
# fails is retried (backoffLimitPerIndex); a retried shard skips what it finished.
apiVersion: batch/v1
kind: Job
metadata:
  name: actiontransfer-batch
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: batch
          image: registry.example.org/actiontransfer:latest
          command: ["/opt/actiontransfer/examples/batch/run-shard.sh", "/work/jobs.csv", "-j", "2"]
          env:
            - name: SHARDS
              value: "4"
            - name: SUMMARY_DIR
              value: /work/summaries
          resources:
            requests: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: actiontransfer-work
