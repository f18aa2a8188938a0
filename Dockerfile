# digmap: multi-stage build. The build stage uses the same install script as README and CI
# and installs to /opt/digmap (cmake --install: digmapd, digmap, the default model, the config
# naming it, the systemd unit). The runtime stage holds that tree and only the packages of
# the libraries digmapd and digmap link (scripts/install-deps.sh --runtime; tests/deploy
# checks the list against the built binaries). Sizes: README "Deploy".
FROM debian:12 AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN bash scripts/install-deps.sh
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DDIGMAP_BUILD_TESTS=OFF \
      -DDIGMAP_BUILD_BENCHMARKS=OFF \
 && cmake --build build -j"$(nproc)" \
 && cmake --install build --prefix /opt/digmap --strip

FROM debian:12-slim AS runtime
COPY scripts/install-deps.sh /tmp/install-deps.sh
# The digmap user as deploy/digmap.sysusers declares it, with a fixed uid/gid 10001 (Kubernetes
# runAsNonRoot needs a numeric one: deploy/k8s); its home is the (empty) data volume.
RUN bash /tmp/install-deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh \
 && groupadd --system --gid 10001 digmap \
 && useradd --system --uid 10001 --gid digmap --no-create-home --home-dir /var/lib/digmap \
      --comment "digmap map server" --shell /usr/sbin/nologin digmap \
 && install -d -o digmap -g digmap -m 0750 /var/lib/digmap
COPY --from=build /opt/digmap /opt/digmap
USER digmap
EXPOSE 50051
VOLUME /var/lib/digmap
# The gRPC health RPC (grpc.health.v1): exit 0 when SERVING. digmapd answers NOT_SERVING until
# its store is open and checked, hence the start period.
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
  CMD ["/opt/digmap/bin/digmap", "--server", "127.0.0.1:50051", "--timeout", "3", "health"]
# Inside the container digmapd must listen beyond loopback to be published; the container's
# network is the trusted one (publish on the host's 127.0.0.1, or configure TLS: docs/security.md).
ENTRYPOINT ["/opt/digmap/bin/digmapd", "--config", "/opt/digmap/etc/digmap/digmapd.conf", \
            "--listen", "0.0.0.0:50051", "--trusted-network", "true"]
