# A Dask cluster on Kubernetes with the Dask Kubernetes operator (install it first:
#   helm install --repo https://helm.dask.org --create-namespace -n dask-operator \
#     --generate-name dask-kubernetes-operator
# then: kubectl apply -f cluster/kubernetes/daskcluster.yaml).
# The image is sandpic's (build it from the repository: pip install . in a python:3.11
# image). Workers write run files into the results volume, a ReadWriteMany claim that
# the machine running the sweep mounts too (or run the sweep in a pod that mounts it).
apiVersion: kubernetes.dask.org/v1
kind: DaskCluster
metadata:
  name: sandpic
spec:
  worker:
    replicas: 4
    spec:
      containers:
        - name: worker
          image: "ghcr.io/your-org/sandpic:latest"
          imagePullPolicy: IfNotPresent
          args:
            - dask-worker
            - --name
            - $(DASK_WORKER_NAME)
            - --nthreads
            - "1"
            - --memory-limit
            - 2GiB
            - --dashboard
            - --dashboard-address
            - "8788"
          env:
            - name: DASK_DISTRIBUTED__WORKER__DAEMON
              value: "False"
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {cpu: "1", memory: 2560Mi}
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: sandpic-results
  scheduler:
    spec:
      containers:
        - name: scheduler
          image: "ghcr.io/your-org/sandpic:latest"
          imagePullPolicy: IfNotPresent
          args:
            - dask-scheduler
          ports:
            - name: tcp-comm
              containerPort: 8786
              protocol: TCP
            - name: http-dashboard
              containerPort: 8787
              protocol: TCP
          readinessProbe:
            httpGet: {port: http-dashboard, path: /health}
            initialDelaySeconds: 5
            periodSeconds: 10
    service:
      type: ClusterIP
      selector:
        dask.org/cluster-name: sandpic
        dask.org/component: scheduler
      ports:
        - name: tcp-comm
          protocol: TCP
          port: 8786
          targetPort: tcp-comm
        - name: http-dashboard
          protocol: TCP
          port: 8787
          targetPort: http-dashboard
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: sandpic-results
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 50Gi
