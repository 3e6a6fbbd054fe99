# A container image with the plahx binary, Fast Downward (the up-fast-downward wheel) and a font
# for `plahx report`. Multi-stage: the build stage has the Rust toolchain, the runtime stage only
# what the binary needs. Build from the repository root:
#   docker build -f deploy/docker/Dockerfile -t plahx:latest .
FROM rust:1.89-bookworm AS build
# llama-cpp-sys-2 (the embedded translation backend) builds llama.cpp with cmake and
# generates its bindings with bindgen, which needs libclang.
RUN apt-get update \
 && apt-get install -y --no-install-recommends cmake libclang-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin plahx

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates fonts-dejavu-core python3 python3-venv \
 && rm -rf /var/lib/apt/lists/* \
 && python3 -m venv /opt/fd \
 && /opt/fd/bin/pip install --no-cache-dir up-fast-downward
ENV PYTHON=/opt/fd/bin/python
COPY --from=build /src/target/release/plahx /usr/local/bin/plahx
RUN useradd --system --uid 10001 plahx
USER plahx
ENTRYPOINT ["plahx"]
CMD ["--help"]
