# KubeRay: a RayJob that brings up a RayCluster (CPU head, GPU workers for the generation actors), runs
# jobs/eval.py from roblm's image (cluster/Dockerfile), then tears the cluster down.
#   kubectl apply -f cluster/kuberay.yaml       (needs the KubeRay operator >= 1.3 and a PVC named roblm-data
#                                                holding /data/roblm/prepared, /data/roblm/checkpoints, /data/alfred)
#   kubectl logs -f job/roblm-eval              (the submitter's log: the job's output)
# The default submission mode (K8sJobMode) runs `ray job submit` in a submitter pod against the head's dashboard
# service: the dashboard listens on every interface inside the cluster (dashboard-host 0.0.0.0), behind token
# authentication, and no Service exposes it outside. Results go to the volume (or s3://, gs:// with credentials).
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: roblm-eval
spec:
  # --planner-actors 2 with --gpus-per-actor 1: the GPU worker group below holds exactly 2 GPUs; actors that
  # cannot be placed end the job after --actor-start-timeout with the resources asked for and the cluster's.
  entrypoint: >-
    python /app/jobs/eval.py --data /data/roblm/prepared --alfred /data/alfred --splits valid_seen,valid_unseen
    --planner roblm --checkpoint /data/roblm/checkpoints/none --planner-actors 2 --gpus-per-actor 1
    --simulator-actors 6 --actor-start-timeout 900 --out /data/roblm/results --resume
  shutdownAfterJobFinishes: true
  ttlSecondsAfterFinished: 600
  activeDeadlineSeconds: 7200          # the whole job, cluster start included
  backoffLimit: 0
  rayClusterSpec:
    rayVersion: "2.61.0"
    # Ray >= 2.61 authenticates with a token; KubeRay makes it and shares it with the submitter
    authOptions: {mode: token}
    headGroupSpec:
      rayStartParams:
        dashboard-host: "0.0.0.0"      # reachable by the submitter pod inside the cluster (not exposed outside)
        num-cpus: "2"
      template:
        spec:
          containers:
            - name: ray-head
              image: your-registry/roblm:cpu
              resources:
                requests: {cpu: "2", memory: 8Gi}
                limits: {cpu: "2", memory: 8Gi}
              volumeMounts:
                - {name: data, mountPath: /data}
          volumes:
            - name: data
              persistentVolumeClaim: {claimName: roblm-data}
    workerGroupSpecs:
      - groupName: gpu                 # one generation actor per GPU
        replicas: 2
        minReplicas: 2
        maxReplicas: 2
        rayStartParams: {num-gpus: "1"}
        template:
          spec:
            containers:
              - name: ray-worker
                image: your-registry/roblm:cu126
                resources:
                  requests: {cpu: "4", memory: 16Gi, nvidia.com/gpu: "1"}
                  limits: {cpu: "4", memory: 16Gi, nvidia.com/gpu: "1"}
                volumeMounts:
                  - {name: data, mountPath: /data}
            volumes:
              - name: data
                persistentVolumeClaim: {claimName: roblm-data}
      - groupName: cpu                 # simulator actors (one CPU each)
        replicas: 2
        minReplicas: 1
        maxReplicas: 4
        rayStartParams: {}
        template:
          spec:
            containers:
              - name: ray-worker
                image: your-registry/roblm:cpu
                resources:
                  requests: {cpu: "4", memory: 8Gi}
                  limits: {cpu: "4", memory: 8Gi}
                volumeMounts:
                  - {name: data, mountPath: /data}
            volumes:
              - name: data
                persistentVolumeClaim: {claimName: roblm-data}
