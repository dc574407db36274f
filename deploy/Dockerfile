# plansidecar server image.  Build from the repo root:
#   docker build -f deploy/Dockerfile -t plansidecar .
# Run (a token is required off loopback; the image holds none):
#   docker run --rm -p 127.0.0.1:5556:5556 -e PLANSIDECAR_API_TOKEN="$(openssl rand -hex 32)" plansidecar
# Every setting is an environment variable the CLI reads (see deploy/README.md); arguments
# after the image name are appended to `plansidecar serve` (e.g. `--robot ur5`).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# Only what the install needs: tests, bench and deploy stay out of the image.
WORKDIR /build
COPY pyproject.toml setup.py README.md ./
COPY protocol ./protocol
COPY client ./client
COPY service ./service
RUN pip install ".[server]" \
    && cd / && rm -rf /build

# Non-root at a fixed uid so Kubernetes' runAsNonRoot can verify it.
RUN useradd --system --uid 10001 --user-group --create-home --home-dir /home/plansidecar plansidecar
USER 10001:10001
WORKDIR /home/plansidecar

# The planning core keeps its self-collision cache under $XDG_CACHE_HOME/plansidecar; mount a
# volume here to keep it across restarts (k8s mounts an emptyDir when the root fs is read-only).
ENV XDG_CACHE_HOME=/home/plansidecar/.cache \
    PLANSIDECAR_HOST=0.0.0.0 \
    PLANSIDECAR_PORT=5556 \
    PLANSIDECAR_ROBOT=panda
# PLANSIDECAR_WORKERS (default: one per core) and PLANSIDECAR_API_TOKEN are set at run time.

EXPOSE 5556

# ping connects over loopback inside the container and reads the same PLANSIDECAR_API_TOKEN.
HEALTHCHECK --interval=30s --timeout=10s --start-period=120s --retries=3 \
    CMD ["plansidecar", "ping", "--host", "127.0.0.1"]

ENTRYPOINT ["plansidecar", "serve"]
CMD []
