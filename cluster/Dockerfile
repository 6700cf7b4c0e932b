# roblm's image for Ray clusters (cluster/ray-cluster.yaml, cluster/kuberay.yaml): Ray, roblm and the tested
# versions of everything (cluster/constraints.txt), CPU or CUDA.
#   CPU:  docker build -f cluster/Dockerfile -t roblm:cpu .
#   CUDA: docker build -f cluster/Dockerfile --build-arg BASE=nvidia/cuda:12.6.3-cudnn-runtime-ubuntu24.04 \
#           --build-arg TORCH_INDEX=https://download.pytorch.org/whl/cu126 -t roblm:cu126 .
# Data, checkpoints and results are not in the image: mount them (a volume) or use s3:// / gs:// paths.
ARG BASE=python:3.11-slim
FROM ${BASE}

# torch's wheel index: .../whl/cpu gives the CPU-only build (no CUDA libraries), .../whl/cu126 the CUDA 12.6 one
ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONUNBUFFERED=1

# CUDA bases bring no Python: install one (the slim Python base already has it)
RUN if ! command -v python3 >/dev/null; then \
      apt-get update && apt-get install -y --no-install-recommends python3 python3-pip python3-venv && \
      rm -rf /var/lib/apt/lists/*; \
    fi && \
    python3 -m venv /opt/roblm
ENV PATH=/opt/roblm/bin:$PATH VIRTUAL_ENV=/opt/roblm

WORKDIR /app
# dependencies first (a layer that survives code changes): torch from its index, the rest pinned
COPY cluster/constraints.txt cluster/constraints.txt
RUN pip install --index-url "${TORCH_INDEX}" "torch==$(grep '^torch==' cluster/constraints.txt | cut -d= -f3)"
COPY pyproject.toml README.md ./
COPY roblm/ roblm/
COPY jobs/ jobs/
COPY cluster/ cluster/
RUN pip install -c cluster/constraints.txt ".[all]" && \
    python -c "import roblm, ray, torch, up_fast_downward; print('roblm image:', torch.__version__, ray.__version__)"

# Ray's dashboard and job API (8265), GCS (6379), client (10001); bound where `ray start` is told to
EXPOSE 6379 8265 10001
CMD ["bash"]
