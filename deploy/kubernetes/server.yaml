# patina-server: stateless (catalog in PostgreSQL, blobs on the shared volume), so any number
# of replicas behind the Service; nginx or an Ingress in front (deploy/nginx/patina.conf).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: patina-server
  labels:
    app.kubernetes.io/name: patina-server
    app.kubernetes.io/part-of: patina
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: patina-server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: patina-server
        app.kubernetes.io/part-of: patina
    spec:
      # SIGTERM lets in-flight requests and uploads finish for up to 10 s.
      terminationGracePeriodSeconds: 20
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: server
          # Built by the operator from a release (the project ships no image).
          image: patina:latest
          command: [patina-server]
          args:
            - --data
            - $(PATINA_DATA)
            - --catalog
            - $(PATINA_CATALOG)
            - --bind
            - 0.0.0.0
            - --port
            - $(PATINA_PORT)
            - --workers
            - "0"
            - --web
            - /usr/local/share/patina/web
          envFrom:
            - configMapRef:
                name: patina-config
          env:
            - name: PATINA_CATALOG
              valueFrom:
                secretKeyRef:
                  name: patina-secrets
                  key: PATINA_CATALOG
            - name: PATINA_ADMIN_TOKEN
              valueFrom:
                secretKeyRef:
                  name: patina-secrets
                  key: PATINA_ADMIN_TOKEN
          ports:
            - name: http
              containerPort: 8080
          readinessProbe:
            httpGet:
              path: /api/health
              port: http
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /api/health
              port: http
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              memory: 1Gi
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
---
apiVersion: v1
kind: Service
metadata:
  name: patina-server
  labels:
    app.kubernetes.io/part-of: patina
spec:
  selector:
    app.kubernetes.io/name: patina-server
  ports:
    - name: http
      port: 80
      targetPort: http
