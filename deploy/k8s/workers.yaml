# The workers: scale the replicas to the cores you want. They connect out to the coordinator's
# Service (they listen on nothing). /dev/shm is a memory-medium emptyDir: the container
# runtime's default 64 MiB is too small for iceoryx2 segments when pods share a node with the
# coordinator; across nodes the workers fall back to gRPC (transport auto).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: plahx-worker
  labels:
    app.kubernetes.io/name: plahx
    app.kubernetes.io/component: worker
spec:
  replicas: 4
  selector:
    matchLabels:
      app.kubernetes.io/name: plahx
      app.kubernetes.io/component: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: plahx
        app.kubernetes.io/component: worker
    spec:
      containers:
        - name: worker
          image: plahx:latest
          command: ["plahx"]
          args: ["worker", "--coordinator", "http://plahx-coordinator:50551", "--token-file", "/etc/plahx/token", "--threads", "1", "--transport", "auto"]
          volumeMounts:
            - name: shm
              mountPath: /dev/shm
            - name: token
              mountPath: /etc/plahx
              readOnly: true
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
            limits:
              cpu: "1"
      volumes:
        - name: shm
          emptyDir:
            medium: Memory
            sizeLimit: 1Gi
        - name: token
          secret:
            secretName: plahx-token
