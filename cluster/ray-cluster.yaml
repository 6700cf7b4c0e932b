# `ray up cluster/ray-cluster.yaml`: a CPU head and GPU workers on AWS, every node running roblm's image
# (cluster/Dockerfile, pushed to your registry). Edit region, instance types, image and bucket as you need.
# Then, from this folder's parent:
#   ray dashboard cluster/ray-cluster.yaml &          # forwards the head's dashboard to your localhost:8265
#   ray job submit --address http://127.0.0.1:8265 -- python /app/jobs/eval.py \
#     --data s3://your-bucket/roblm/prepared --alfred /data/alfred --checkpoint s3://your-bucket/roblm/ckpt/none \
#     --out s3://your-bucket/roblm/results --planner-actors 2 --gpus-per-actor 1 --simulator-actors 8
# Data and results live in S3 (every node reads and writes there; a relative --out is refused); the ALFRED
# layouts and object-type table are mounted from this machine (file_mounts).
cluster_name: roblm
max_workers: 8
upscaling_speed: 1.0
idle_timeout_minutes: 10
docker:
  image: your-registry/roblm:cpu            # docker build -f cluster/Dockerfile -t your-registry/roblm:cpu .
  worker_image: your-registry/roblm:cu126   # the CUDA build (see cluster/Dockerfile) for GPU workers
  container_name: roblm
  pull_before_run: true
  run_options: ["--ulimit nofile=65536:65536"]
provider:
  type: aws
  region: us-west-2
  cache_stopped_nodes: false
auth:
  ssh_user: ubuntu
available_node_types:
  head:
    resources: {}
    node_config:
      InstanceType: m5.2xlarge
      ImageId: latest_dlami
      IamInstanceProfile: {Name: roblm-s3-access}   # read/write the bucket above
  gpu_worker:
    min_workers: 0
    max_workers: 8
    # the autoscaler adds these when generation actors ask for GPUs (--gpus-per-actor), not guessed at start
    resources: {}
    node_config:
      InstanceType: g5.xlarge          # one NVIDIA A10G per worker: one generation actor each
      ImageId: latest_dlami
      IamInstanceProfile: {Name: roblm-s3-access}
  cpu_worker:
    min_workers: 0
    max_workers: 8
    resources: {}
    node_config:
      InstanceType: c5.2xlarge         # simulator and Fast Downward actors
      ImageId: latest_dlami
      IamInstanceProfile: {Name: roblm-s3-access}
head_node_type: head
file_mounts:
  /data/alfred: ./data/alfred          # your ALFRED download (roblm data fetch --dest data/alfred)
  # Ray >= 2.61 authenticates with a token: make it once here (`ray get-auth-token --generate`); every node
  # and this machine's `ray job submit` use the same one.
  ~/.ray/auth_token: ~/.ray/auth_token
# the image holds roblm and its pinned dependencies: nothing to install on the nodes
setup_commands: []
head_start_ray_commands:
  - ray stop
  # Dashboard on the head's localhost only; reach it through `ray dashboard` port forwarding.
  - ray start --head --port=6379 --dashboard-host=127.0.0.1 --autoscaling-config=~/ray_bootstrap_config.yaml
worker_start_ray_commands:
  - ray stop
  - ray start --address=$RAY_HEAD_IP:6379
