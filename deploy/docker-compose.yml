# One plansidecar server on this host, reachable from this host only.
#   export PLANSIDECAR_API_TOKEN="$(openssl rand -hex 32)"   # or put it in deploy/.env
#   docker compose -f deploy/docker-compose.yml up -d
# Agents on the same host connect to tcp://127.0.0.1:5556 with the same token.
# The variable names are the ones `plansidecar serve` reads (deploy/README.md lists them).
name: plansidecar

services:
  plansidecar:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: plansidecar:latest
    restart: unless-stopped
    ports:
      # Loopback on the host: the sidecar serves agents on this machine, not the network.
      - "127.0.0.1:5556:5556"
    environment:
      PLANSIDECAR_HOST: "0.0.0.0"  # inside the container; the port mapping above limits exposure
      PLANSIDECAR_PORT: "5556"
      PLANSIDECAR_ROBOT: "${PLANSIDECAR_ROBOT:-panda}"
      PLANSIDECAR_WORKERS: "${PLANSIDECAR_WORKERS:-2}"
      # Required: the server refuses a non-loopback bind without a token. Never commit it.
      PLANSIDECAR_API_TOKEN: "${PLANSIDECAR_API_TOKEN:?set PLANSIDECAR_API_TOKEN (openssl rand -hex 32)}"
      # Event loop under SCHED_RR, so ping and replies preempt busy workers; with the ulimit below.
      # PLANSIDECAR_REALTIME_PRIORITY: "1"
      # And a 1 ms tick on every CPU while plans fill them (the same ulimit):
      # PLANSIDECAR_PREEMPT_TICK_MS: "1"
    # ulimits:
    #   rtprio: 1
    volumes:
      # Keeps the self-collision cache across restarts (XDG_CACHE_HOME in the image).
      - plansidecar-cache:/home/plansidecar/.cache
    stop_signal: SIGTERM
    stop_grace_period: 40s  # in-flight plans are answered before exit
    healthcheck:
      test: ["CMD", "plansidecar", "ping", "--host", "127.0.0.1"]
      interval: 30s
      timeout: 10s
      start_period: 120s
      retries: 3

volumes:
  plansidecar-cache:
