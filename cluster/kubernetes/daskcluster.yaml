# A Dask cluster on Kubernetes with the Dask Kubernetes operator (install it first:
#   helm install --repo https://helm.dask.org --create-namespace -n dask-operator \
#     --generate-name dask-kubernetes-operator
# then: kubectl apply -f cluster/kubernetes/daskcluster.yaml).
# The image is sandpic's (build it from the repository: pip install . in a python:3.11
# image), with the sweep and scene files at the path the sweep reads them from. The
# workers see no results folder: they ship each run file back through the scheduler, and
# the sweep's process stores it at its --out (an object store: s3://bucket/NAME). So the
# workers need no volume and no credentials for the bucket.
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
