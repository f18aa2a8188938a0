# digmapd on Kubernetes: one StatefulSet replica per shard of sites, each with its own
# volume (the SQLite store is one writer's file: never share it between pods), a headless
# Service for stable per-pod names, gRPC health probes (Kubernetes >= 1.24 grpc probes on
# grpc.health.v1), resource limits, and a locked-down container. docs/scaling.md says how
# sites are sharded across replicas. Apply: kubectl apply -f deploy/k8s/digmapd.yaml
# (image: docker build -t digmap . and push it where the cluster pulls from; tls Secret:
# see the comments in the ConfigMap).
apiVersion: v1
kind: ConfigMap
metadata:
  name: digmapd-config
  labels: {app.kubernetes.io/name: digmapd}
data:
  digmapd.conf: |
    # All interfaces inside the pod; the Service decides who reaches it. Plaintext only on
    # the cluster network (trusted_network); for clients outside it set tls_cert / tls_key
    # from a Secret mounted under /etc/digmap/tls and drop trusted_network.
    listen_address = 0.0.0.0:50051
    trusted_network = true
    # API tokens (docs/security.md): on once the store holds one; make the first admin token
    # with `kubectl exec digmapd-0 -- digmapd token create --role admin` while scaled to 0
    # or on a copy of the volume (the token CLI needs the daemon stopped).
    auth = auto
    data_dir = /var/lib/digmap
    log_level = info
    workers = 2
    max_message_bytes = 67108864
    shutdown_grace_ms = 20000
    rpc_min_pollers = 2
    rpc_max_pollers = 16
    max_queued_uploads = 32
    backup_keep = 7
    metrics_address = 0.0.0.0:9464
---
apiVersion: v1
kind: Service
metadata:
  name: digmapd
  labels: {app.kubernetes.io/name: digmapd}
spec:
  clusterIP: None  # headless: digmapd-0.digmapd, digmapd-1.digmapd, ... one per shard
  selector: {app.kubernetes.io/name: digmapd}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9464, targetPort: metrics}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: digmapd
  labels: {app.kubernetes.io/name: digmapd}
spec:
  serviceName: digmapd
  replicas: 1  # one per shard of sites (docs/scaling.md); each replica owns its volume
  podManagementPolicy: Parallel
  selector:
    matchLabels: {app.kubernetes.io/name: digmapd}
  template:
    metadata:
      labels: {app.kubernetes.io/name: digmapd}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 30  # > shutdown_grace_ms: in-flight calls finish
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001   # the image's digmap user (Dockerfile)
        runAsGroup: 10001
        fsGroup: 10001     # the volume is group-writable for it
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: digmapd
          image: digmap:latest
          imagePullPolicy: IfNotPresent
          command: ["/opt/digmap/bin/digmapd", "--config", "/etc/digmap/digmapd.conf"]
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          # NOT_SERVING until the store is open, migrated and checked: a large store takes a
          # while after a restart, hence the startup probe's budget (5 min).
          startupProbe:
            grpc: {port: 50051}
            periodSeconds: 5
            failureThreshold: 60
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 10
            timeoutSeconds: 3
          livenessProbe:
            grpc: {port: 50051}
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
          resources:
            # A 4M-cell upload peaks near 1.5 GiB; the limit leaves room for two workers
            # and the costmap caches. Raise both with larger sites (max_site_cells).
            requests: {cpu: "2", memory: 3Gi}
            limits: {cpu: "4", memory: 8Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: data, mountPath: /var/lib/digmap}
            - {name: config, mountPath: /etc/digmap, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: config
          configMap: {name: digmapd-config}
        - name: tmp
          emptyDir: {sizeLimit: 1Gi}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 100Gi}
