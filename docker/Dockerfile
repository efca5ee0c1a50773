# threadneedle on Debian 12, two stages:
#   build    installs exactly scripts/packages.txt (the list scripts/setup.sh installs), builds the
#            stack with scripts/setup.sh and makes the Debian package (cpack -G DEB, cmake/TnInstall.cmake);
#   runtime  (the default target) holds only that package and the runtime dependencies it declares
#            (apt resolves its Depends: Fast DDS, yaml-cpp, libsystemd, fastdds-tools, ...), and runs
#            as the unprivileged user `tn`: the SITL demo of the installed stack (docker/sitl.sh).
#   docker build -f docker/Dockerfile -t threadneedle .                  # from the repository root
#   docker run --rm --shm-size=1g threadneedle                           # SITL: a 3-wall maze, FLY {...}
#   docker run --rm --shm-size=1g threadneedle tn spy list               # any tn command
#   docker build -f docker/Dockerfile --target build -t threadneedle-dev .   # the build tree, ./scripts/test.sh
# Fast DDS shared memory needs more than Docker's default 64 MiB /dev/shm (16 MiB per participant).

# ---------------------------------------------------------------- build
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8
WORKDIR /opt/threadneedle-src
# The package list comes from the build context, never duplicated here (tests/ops/check_dockerfile.sh
# checks that this parses it the way scripts/setup.sh does).
COPY scripts/packages.txt /tmp/packages.txt
RUN apt-get update -qq \
 && pkgs=$(sed -e 's/#.*//' -e 's/[[:space:]]//g' /tmp/packages.txt | grep -v '^$') \
 && apt-get install -y -qq --no-install-recommends $pkgs \
 && rm -rf /var/lib/apt/lists/*
COPY . /opt/threadneedle-src
# Build trees copied from a developer checkout would point CMake at other paths: start clean.
RUN rm -rf build build-* \
 && ./scripts/setup.sh \
 && cpack --config build/CPackConfig.cmake -G DEB -B /tmp/deb \
 && mkdir -p /deb && cp /tmp/deb/threadneedle_*.deb /deb/

# ---------------------------------------------------------------- runtime
FROM debian:12 AS runtime
ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8
# Only the package; apt installs what its Depends name, nothing else (no recommends, no compilers).
COPY --from=build /deb/ /tmp/deb/
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends /tmp/deb/threadneedle_*.deb \
 && rm -rf /var/lib/apt/lists/* /tmp/deb
COPY docker/sitl.sh /usr/local/bin/tn-sitl
# An unprivileged user; DDS shared memory (/dev/shm) and the flight output (/tmp) are all it writes.
RUN useradd --create-home --home-dir /home/tn --shell /bin/sh --user-group tn
USER tn
WORKDIR /home/tn
CMD ["tn-sitl"]
