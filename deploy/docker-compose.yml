# digmapd in Docker with its data on a named volume:
#   docker compose -f deploy/docker-compose.yml up -d --build
#   docker compose -f deploy/docker-compose.yml ps        # "healthy" once SERVING
services:
  digmapd:
    build:
      context: ..
      dockerfile: Dockerfile
    image: digmap:latest
    ports:
      - "127.0.0.1:50051:50051"  # the image trusts its container network: docs/security.md
    volumes:
      - digmap-data:/var/lib/digmap
    # The image's HEALTHCHECK, spelled out: the gRPC health RPC, exit 0 when SERVING.
    healthcheck:
      test: ["CMD", "/opt/digmap/bin/digmap", "--server", "127.0.0.1:50051", "--timeout", "3",
             "health"]
      interval: 30s
      timeout: 5s
      start_period: 60s
      retries: 3
    # SIGTERM: graceful shutdown (health NOT_SERVING, in-flight calls get shutdown_grace_ms).
    stop_signal: SIGTERM
    stop_grace_period: 30s
    restart: unless-stopped

volumes:
  digmap-data:
