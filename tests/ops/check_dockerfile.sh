#!/usr/bin/env bash
# Static checks of docker/Dockerfile (no Docker engine here): Debian 12 base; the packages come
# from scripts/packages.txt, parsed exactly as scripts/setup.sh parses it (both pipelines are
# extracted and run on the real file); no package is named in the Dockerfile itself; the stack is
# built with scripts/setup.sh; ./scripts/demo.sh is the default command.
#   check_dockerfile.sh REPO_DIR
set -euo pipefail
repo=$1
df=$repo/docker/Dockerfile pk=$repo/scripts/packages.txt setup=$repo/scripts/setup.sh
fail=0
err() { echo "check_dockerfile: $*"; fail=1; }
[ -f "$df" ] || { echo "check_dockerfile: $df is missing"; exit 1; }

grep -Eq '^FROM (docker\.io/(library/)?)?debian:(12|bookworm)([.-][A-Za-z0-9.]*)?$' "$df" || err "$df: base is not debian:12"
grep -Eq '^COPY +scripts/packages\.txt +/tmp/packages\.txt$' "$df" || err "$df: does not COPY scripts/packages.txt"
grep -Eq 'apt-get install .*\$pkgs' "$df" || err "$df: does not apt-get install the parsed \$pkgs"
grep -Eq '^ *(RUN|&&).*\./scripts/setup\.sh' "$df" || err "$df: does not build with ./scripts/setup.sh"
grep -Eq '^CMD \["\./scripts/demo\.sh"\]$' "$df" || err "$df: default command is not ./scripts/demo.sh"

# The two parsers, extracted and run on the real list.
docker_pipe=$(sed -n 's/.*pkgs=\$(\(.*\)) *\\$/\1/p' "$df")
setup_pipe=$(sed -n 's/^mapfile -t wanted < <(\(.*\))$/\1/p' "$setup")
[ -n "$docker_pipe" ] || err "$df: no 'pkgs=\$(...)' line found"
[ -n "$setup_pipe" ] || err "$setup: no 'mapfile -t wanted < <(...)' line found"
if [ -n "$docker_pipe" ] && [ -n "$setup_pipe" ]; then
  from_docker=$(bash -c "${docker_pipe//\/tmp\/packages.txt/$pk}")
  from_setup=$(cd "$repo" && bash -c "$setup_pipe")
  [ -n "$from_docker" ] || err "the Dockerfile's pipeline yields no package"
  [ "$from_docker" = "$from_setup" ] || { err "the Dockerfile and setup.sh parse packages.txt differently:";
    diff <(echo "$from_docker") <(echo "$from_setup") || true; }
  for must in libfastrtps-dev fastddsgen cmake systemd; do
    grep -qx "$must" <<<"$from_docker" || err "parsed list lacks $must"
  done
  # No package list duplicated into the Dockerfile.
  while read -r p; do
    grep -v '^#' "$df" | grep -Eq "(^|[[:space:]])$p([[:space:]]|$)" && err "$df names package '$p' itself"
  done <<<"$from_docker"
fi
if [ "$fail" -ne 0 ]; then exit 1; fi
echo "check_dockerfile: ok ($(wc -l <<<"$from_docker") packages from scripts/packages.txt)"
