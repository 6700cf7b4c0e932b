# KubeRay: a RayJob that brings up a RayCluster (CPU head, GPU workers), runs jobs/eval.py, then tears down.
# kubectl apply -f cluster/kuberay.yaml   (needs the KubeRay operator; image must hold roblm and the data volume)
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: roblm-eval
spec:
  entrypoint: >-
    python jobs/eval.py --data /data/roblm/prepared --alfred /data/alfred --splits valid_seen,valid_unseen
    --planner roblm --checkpoint /data/roblm/checkpoints/none --planner-actors 4 --simulator-actors 8
    --out /data/roblm/results
  shutdownAfterJobFinishes: true
  ttlSecondsAfterFinished: 600
  runtimeEnvYAML: |
    working_dir: /app
  rayClusterSpec:
    rayVersion: "2.61.0"
    # Ray >= 2.61 authenticates with a token; KubeRay makes and shares it when asked:
    authOptions: {mode: token}
    headGroupSpec:
      rayStartParams:
        dashboard-host: "127.0.0.1"   # not exposed; use kubectl port-forward to reach it
      template:
        spec:
          containers:
            - name: ray-head
              image: your-registry/roblm:latest
              resources:
                limits: {cpu: "4", memory: 16Gi}
              volumeMounts:
                - {name: data, mountPath: /data}
          volumes:
            - name: data
              persistentVolumeClaim: {claimName: roblm-data}
    workerGroupSpecs:
      - groupName: gpu
        replicas: 2
        minReplicas: 0
        maxReplicas: 8
        rayStartParams: {}
        template:
          spec:
            containers:
              - name: ray-worker
                image: your-registry/roblm:latest
                resources:
                  limits: {cpu: "8", memory: 32Gi, nvidia.com/gpu: "1"}
                volumeMounts:
                  - {name: data, mountPath: /data}
            volumes:
              - name: data
                persistentVolumeClaim: {claimName: roblm-data}
