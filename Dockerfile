# digmap: multi-stage build. The build stage uses the same install script as README and CI.
FROM debian:12 AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN bash scripts/install-deps.sh
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DDIGMAP_BUILD_TESTS=OFF \
      -DDIGMAP_BUILD_BENCHMARKS=OFF \
 && cmake --build build -j"$(nproc)" \
 && cmake --install build --prefix /opt/digmap

FROM debian:12-slim AS runtime
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN bash /tmp/install-deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh \
 && useradd --system --home /var/lib/digmap --create-home digmap
COPY --from=build /opt/digmap /opt/digmap
COPY deploy/digmapd.conf /etc/digmap/digmapd.conf
USER digmap
EXPOSE 50051
VOLUME /var/lib/digmap
ENTRYPOINT ["/opt/digmap/bin/digmapd", "--config", "/etc/digmap/digmapd.conf"]
