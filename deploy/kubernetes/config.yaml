# Settings every Patina pod reads (docs/deploy.md). The catalog URL (with its password) and the
# admin token are in the Secret below; replace both before applying:
#   kubectl create secret generic patina-secrets \
#     --from-literal=PATINA_CATALOG=postgresql://patina:PASSWORD@postgres:5432/patina \
#     --from-literal=PATINA_ADMIN_TOKEN="$(openssl rand -hex 32)" --dry-run=client -o yaml
apiVersion: v1
kind: ConfigMap
metadata:
  name: patina-config
  labels:
    app.kubernetes.io/part-of: patina
data:
  PATINA_DATA: /var/lib/patina
  PATINA_PORT: "8080"
---
apiVersion: v1
kind: Secret
metadata:
  name: patina-secrets
  labels:
    app.kubernetes.io/part-of: patina
type: Opaque
stringData:
  PATINA_CATALOG: postgresql://patina:CHANGE-ME@postgres:5432/patina
  PATINA_ADMIN_TOKEN: CHANGE-ME
---
# The blob root: uploads, staging, published versions, the bake cache. Servers and workers
# mount it together, so it needs ReadWriteMany (NFS, CephFS, EFS...); an S3-compatible blob
# store is the next implementation (docs/architecture.md) and will replace it.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: patina-blobs
  labels:
    app.kubernetes.io/part-of: patina
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 500Gi
