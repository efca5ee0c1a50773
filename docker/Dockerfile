# threadneedle on Debian 12: installs exactly scripts/packages.txt (the list scripts/setup.sh
# installs), builds the stack with scripts/setup.sh and runs the demo by default.
#   docker build -f docker/Dockerfile -t threadneedle .        # from the repository root
#   docker run --rm --shm-size=1g threadneedle                 # ./scripts/demo.sh
#   docker run --rm -it --shm-size=1g threadneedle bash        # build/bin/tn help, ./scripts/test.sh
# Fast DDS shared memory needs more than Docker's default 64 MiB /dev/shm (16 MiB per participant).
FROM debian:12

ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8
WORKDIR /opt/threadneedle

# The package list comes from the build context, never duplicated here (tests/ops/check_dockerfile.sh
# checks that this parses it the way scripts/setup.sh does).
COPY scripts/packages.txt /tmp/packages.txt
RUN apt-get update -qq \
 && pkgs=$(sed -e 's/#.*//' -e 's/[[:space:]]//g' /tmp/packages.txt | grep -v '^$') \
 && apt-get install -y -qq --no-install-recommends $pkgs \
 && rm -rf /var/lib/apt/lists/*

COPY . /opt/threadneedle
# Build trees copied from a developer checkout would point CMake at other paths: start clean.
RUN rm -rf build build-* \
 && ./scripts/setup.sh

CMD ["./scripts/demo.sh"]
