# `ray up cluster/ray-cluster.yaml`: a head and GPU workers on AWS (edit region, types, image as you need).
# Then: ray job submit --address http://127.0.0.1:8265 --working-dir . -- python jobs/eval.py ...
# (with `ray dashboard cluster/ray-cluster.yaml` forwarding the dashboard to your localhost).
cluster_name: roblm
max_workers: 8
upscaling_speed: 1.0
provider:
  type: aws
  region: us-west-2
  cache_stopped_nodes: true
auth:
  ssh_user: ubuntu
available_node_types:
  head:
    resources: {}
    node_config:
      InstanceType: m5.2xlarge
      ImageId: latest_dlami
  gpu_worker:
    min_workers: 0
    max_workers: 8
    resources: {}
    node_config:
      InstanceType: g5.xlarge          # one NVIDIA A10G per worker: one generation actor each
      ImageId: latest_dlami
head_node_type: head
file_mounts:
  /data/alfred: ./data/alfred          # your ALFRED download (roblm data fetch --dest data/alfred)
  # Ray >= 2.61 authenticates with a token: make it once here (`ray get-auth-token --generate`); every node
  # and this machine's `ray job submit` use the same one.
  ~/.ray/auth_token: ~/.ray/auth_token
setup_commands:
  - pip install -q "torch>=2.4,<2.14" "ray[default]>=2.30"
  - pip install -q -e ~/roblm || true
head_start_ray_commands:
  - ray stop
  # Dashboard on the head's localhost only; reach it through `ray dashboard` port forwarding.
  - ray start --head --port=6379 --dashboard-host=127.0.0.1 --autoscaling-config=~/ray_bootstrap_config.yaml
worker_start_ray_commands:
  - ray stop
  - ray start --address=$RAY_HEAD_IP:6379
