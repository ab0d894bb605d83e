# medmeshd image: build stage with the project's own install script, runtime stage with only the
# shared libraries medmeshd links (ldd of the Debian 12 build). Build from the repository root:
#   docker build -f docker/Dockerfile -t medmesh/medmeshd:0.1.0 .
# The base is an ARG so that an offline build can point at a local bookworm image.
ARG BASE=debian:bookworm

FROM ${BASE} AS build
ARG RUN_TESTS=0
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . /src
# three.js for the web viewer, from the committed lock file (cmake --install copies what the page loads).
RUN rm -rf /src/web/node_modules && npm ci --prefix /src/web --omit=dev --no-audit --no-fund \
 && cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DMEDMESH_BUILD_BENCH=OFF \
      -DMEDMESH_BUILD_TESTS=$([ "$RUN_TESTS" = 1 ] && echo ON || echo OFF) \
 && ninja -C /build medmeshd medmesh \
 && if [ "$RUN_TESTS" = 1 ]; then ninja -C /build && ctest --test-dir /build -R 'Server|proto' --output-on-failure; fi \
 && cmake --install /build --prefix /opt/medmesh
# Every shipped model and card (medmeshd fails fast at start when none is valid).
RUN mkdir -p /opt/medmesh/share/medmesh/models \
 && for f in /src/models/*.mmodel.json /src/models/*.md; do [ -e "$f" ] && cp "$f" /opt/medmesh/share/medmesh/models/; done; \
    ls /opt/medmesh/share/medmesh/models/*.mmodel.json

FROM ${BASE} AS runtime
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libcpp-httplib0.11 libdraco7 libopenmesh1 libnifti2-2 libznz3 libteem2 libtbb12 libspdlog1.10 libfmt9 \
      libssl3 libbrotli1 zlib1g libpng16-16 libdcmtk17 libhiredis0.14 curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --no-create-home medmesh
COPY --from=build /opt/medmesh /opt/medmesh
ENV PATH=/opt/medmesh/bin:$PATH \
    MEDMESHD_HOST=0.0.0.0 \
    MEDMESHD_PORT=8080 \
    MEDMESHD_MODELS=/opt/medmesh/share/medmesh/models
USER 10001
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
ENTRYPOINT ["/opt/medmesh/bin/medmeshd"]
