# A sweep as a Job: the spec comes from a ConfigMap, results go to a volume (results.jsonl,
# then the report). Rerunning the Job with the same volume skips finished jobs.
#   kubectl create configmap plahx-spec --from-file=spec.toml=experiments/npop-scaling.toml
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: plahx-results
  labels:
    app.kubernetes.io/name: plahx
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: plahx-sweep
  labels:
    app.kubernetes.io/name: plahx
    app.kubernetes.io/component: sweep
spec:
  backoffLimit: 3
  template:
    metadata:
      labels:
        app.kubernetes.io/name: plahx
        app.kubernetes.io/component: sweep
    spec:
      restartPolicy: OnFailure
      containers:
        - name: sweep
          image: plahx:latest
          command: ["plahx"]
          args: ["sweep", "--spec", "/etc/plahx-spec/spec.toml", "--out", "/results", "--cluster", "http://plahx-coordinator:50551", "--token-file", "/etc/plahx/token"]
          volumeMounts:
            - name: spec
              mountPath: /etc/plahx-spec
              readOnly: true
            - name: results
              mountPath: /results
            - name: token
              mountPath: /etc/plahx
              readOnly: true
      volumes:
        - name: spec
          configMap:
            name: plahx-spec
        - name: results
          persistentVolumeClaim:
            claimName: plahx-results
        - name: token
          secret:
            secretName: plahx-token
