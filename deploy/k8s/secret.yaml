# The cluster's token. Every worker and client presents it; the coordinator listens on all
# addresses only because it has one. Replace the value before applying:
#   kubectl create secret generic plahx-token --from-literal=token="$(head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n')"
apiVersion: v1
kind: Secret
metadata:
  name: plahx-token
  labels:
    app.kubernetes.io/name: plahx
type: Opaque
stringData:
  token: replace-me-with-a-long-random-string
