# patina-bake workers: claim jobs from the shared catalog (FOR UPDATE SKIP LOCKED on
# PostgreSQL), bake, publish to the shared blob root. Scale replicas with the queue
# (docs/deploy.md, sizing); a pod killed mid-bake loses its lease and another pod takes over.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: patina-worker
  labels:
    app.kubernetes.io/name: patina-worker
    app.kubernetes.io/part-of: patina
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: patina-worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: patina-worker
        app.kubernetes.io/part-of: patina
    spec:
      # SIGTERM: the worker gives its job back without using an attempt, then exits.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: worker
          image: patina:latest
          command: [patina-bake]
          args:
            - --data
            - $(PATINA_DATA)
            - --catalog
            - $(PATINA_CATALOG)
            - --worker-id
            - $(POD_NAME)
          envFrom:
            - configMapRef:
                name: patina-config
          env:
            - name: PATINA_CATALOG
              valueFrom:
                secretKeyRef:
                  name: patina-secrets
                  key: PATINA_CATALOG
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
          resources:
            # A 20M-triangle bake: ~102 CPU-s and 1.1 GB peak (docs/benchmarks.md).
            requests:
              cpu: "2"
              memory: 1536Mi
            limits:
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: blobs
              mountPath: /var/lib/patina
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: blobs
          persistentVolumeClaim:
            claimName: patina-blobs
        - name: tmp
          emptyDir: {}
