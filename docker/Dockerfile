# syntax=docker/dockerfile:1
# mocapnet-server image. Build from the repository root:
#   docker build -f docker/Dockerfile -t mocapnet:latest .
# docker/README.md says what was and was not executed of this file.

# ---- build: the -dev packages, CMake, the compiler ---------------------------
FROM debian:12-slim AS build
WORKDIR /src
# The package list lives in scripts/install-deps.sh only; --no-tests leaves
# out GoogleTest, Google Benchmark and the test models, which this build skips.
COPY scripts/install-deps.sh scripts/
RUN bash scripts/install-deps.sh --no-tests && rm -rf /var/lib/apt/lists/*
COPY . .
# PORTABLE: x86-64-v3 (AVX2 + FMA) instead of -march=native, so the image runs
# on other hosts than the one that built it.
RUN MOCAPNET_JOBS="$(nproc)" bash scripts/build.sh \
      -DMOCAPNET_PORTABLE=ON -DMOCAPNET_BUILD_TESTS=OFF -DMOCAPNET_BUILD_BENCHMARKS=OFF

# ---- runtime: the shared libraries the binaries load, nothing else -----------
FROM debian:12-slim
# The packages of the libraries the binaries link directly (readelf -d: NEEDED;
# each file mapped to its package with dpkg -S). apt brings what those link
# in turn (libssl3, libbrotli1, zlib1g, libsodium23, ...; the full ldd list
# and its packages are in docker/README.md). libc6 is in the base image.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libcpp-httplib0.11 libzmq5 libhiredis0.14 libstdc++6 libgcc-s1 \
      libceres3 libgoogle-glog0v6 libsimdjson14 \
 && rm -rf /var/lib/apt/lists/*
RUN groupadd --system --gid 10001 mocapnet \
 && useradd --system --uid 10001 --gid 10001 --home-dir /opt/mocapnet --shell /usr/sbin/nologin mocapnet
WORKDIR /opt/mocapnet
# The server, and the command line and client for use inside the container.
COPY --from=build /src/build/bin/mocapnet-server /src/build/bin/mocapnet /src/build/bin/mocapnet-client \
     /usr/local/bin/
COPY models/ models/
COPY docker/healthcheck.sh /usr/local/bin/mocapnet-healthcheck

# Every server option has a MOCAPNET_* variable (mocapnet-server --help);
# these are the image's defaults. In a container the server must listen on
# all interfaces; the binary's own default stays 127.0.0.1.
ENV MOCAPNET_MODELS=/opt/mocapnet/models \
    MOCAPNET_HTTP=0.0.0.0:8080 \
    MOCAPNET_ZMQ=tcp://0.0.0.0:5555 \
    MOCAPNET_LOG_JSON=1
EXPOSE 8080 5555
# Numeric, so that Kubernetes' runAsNonRoot can check it.
USER 10001:10001
# Docker's check; Kubernetes uses its own httpGet probes (docker/k8s/).
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 CMD ["mocapnet-healthcheck"]
# Exec form: the server is PID 1 and gets SIGTERM itself. It blocks SIGINT and
# SIGTERM in every thread and sigwaits for them, so the kernel's PID-1 rule
# (no default action for signals without a handler) does not matter, and it
# stops gracefully (exit 0). It starts no children, so there are no zombies to reap.
ENTRYPOINT ["mocapnet-server"]
