# The coordinator: one replica (it owns the job queue), its journal on a persistent volume so a
# rescheduled pod reruns unfinished jobs and never reruns finished ones.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: plahx-state
  labels:
    app.kubernetes.io/name: plahx
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: plahx-coordinator
  labels:
    app.kubernetes.io/name: plahx
    app.kubernetes.io/component: coordinator
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: plahx
      app.kubernetes.io/component: coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: plahx
        app.kubernetes.io/component: coordinator
    spec:
      containers:
        - name: coordinator
          image: plahx:latest
          command: ["plahx"]
          args: ["coordinator", "--listen", "0.0.0.0:50551", "--state-dir", "/var/lib/plahx", "--token-file", "/etc/plahx/token", "--no-shm"]
          ports:
            - name: grpc
              containerPort: 50551
          readinessProbe:
            tcpSocket:
              port: grpc
          volumeMounts:
            - name: state
              mountPath: /var/lib/plahx
            - name: token
              mountPath: /etc/plahx
              readOnly: true
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
      volumes:
        - name: state
          persistentVolumeClaim:
            claimName: plahx-state
        - name: token
          secret:
            secretName: plahx-token
---
apiVersion: v1
kind: Service
metadata:
  name: plahx-coordinator
  labels:
    app.kubernetes.io/name: plahx
spec:
  selector:
    app.kubernetes.io/name: plahx
    app.kubernetes.io/component: coordinator
  ports:
    - name: grpc
      port: 50551
      targetPort: grpc
