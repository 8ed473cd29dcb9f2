# A push map as a Kubernetes indexed Job: 8 pods, each running slice
# JOB_COMPLETION_INDEX of 8 into a shared volume; merge afterwards with
#   stepstack push-map --merge /results/slice_* --out /results/merged
# The image is any that holds the built binary and the mjcf/ folder (e.g. a
# Debian 12 image with scripts/setup-debian.sh run and `cargo build --release`).
apiVersion: batch/v1
kind: Job
metadata:
  name: stepstack-push-map
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: slice
          image: stepstack:latest
          workingDir: /stepstack
          command: ["/bin/sh", "-c"]
          args:
            - >-
              target/release/stepstack push-map --directions 32 --resolution 1
              --shard "${JOB_COMPLETION_INDEX}/8" --jobs 2
              --out "/results/slice_${JOB_COMPLETION_INDEX}"
          resources:
            requests:
              cpu: "2"
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: stepstack-results
