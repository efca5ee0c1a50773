#!/usr/bin/env bash
# Static checks of docker/Dockerfile (no Docker engine here). Two stages on Debian 12:
#   build    the packages come from scripts/packages.txt, parsed exactly as scripts/setup.sh parses it
#            (both pipelines are extracted and run on the real file); the stack is built with
#            scripts/setup.sh and packaged with cpack -G DEB;
#   runtime  the last stage: only the package from the build stage (COPY --from=build) installed by
#            apt (which resolves its declared Depends), nothing from packages.txt, no compiler, and a
#            non-root USER; a default command.
# No package is named in the Dockerfile itself; docker/sitl.sh (the runtime's command) parses.
#   check_dockerfile.sh REPO_DIR
set -euo pipefail
repo=$1
df=$repo/docker/Dockerfile pk=$repo/scripts/packages.txt setup=$repo/scripts/setup.sh
fail=0
err() { echo "check_dockerfile: $*"; fail=1; }
[ -f "$df" ] || { echo "check_dockerfile: $df is missing"; exit 1; }

base='(docker\.io/(library/)?)?debian:(12|bookworm)([.-][A-Za-z0-9.]*)?'
mapfile -t froms < <(grep -E '^FROM ' "$df")
[ "${#froms[@]}" -eq 2 ] || err "$df: expected two stages (build, runtime), found ${#froms[@]} FROM lines"
grep -Eq "^FROM $base +AS +build$" "$df" || err "$df: no 'FROM debian:12 AS build' stage"
grep -Eq "^FROM $base +AS +runtime$" <<<"${froms[-1]:-}" || err "$df: the last stage is not 'FROM debian:12 AS runtime'"
# The two stages' text.
build_stage=$(sed -n '/^FROM .* AS build$/,/^FROM /p' "$df")
runtime_stage=$(sed -n '/^FROM .* AS runtime$/,$p' "$df")

grep -Eq '^COPY +scripts/packages\.txt +/tmp/packages\.txt$' <<<"$build_stage" || err "build stage: does not COPY scripts/packages.txt"
grep -Eq 'apt-get install .*\$pkgs' <<<"$build_stage" || err "build stage: does not apt-get install the parsed \$pkgs"
grep -Eq '^ *(RUN|&&).*\./scripts/setup\.sh' <<<"$build_stage" || err "build stage: does not build with ./scripts/setup.sh"
grep -Eq 'cpack .*-G DEB' <<<"$build_stage" || err "build stage: does not make the Debian package (cpack -G DEB)"

grep -q 'packages\.txt\|\$pkgs\|setup\.sh' <<<"$runtime_stage" && err "runtime stage: installs from packages.txt or builds"
grep -Eq '^COPY +--from=build ' <<<"$runtime_stage" || err "runtime stage: takes nothing from the build stage"
inst=$(grep -E 'apt-get install' <<<"$runtime_stage" || true)
[ "$(wc -l <<<"$inst")" -eq 1 ] && [ -n "$inst" ] || err "runtime stage: expected one apt-get install"
grep -Eq -- '--no-install-recommends' <<<"$inst" || err "runtime stage: apt-get install without --no-install-recommends"
args=$(sed -e 's/.*apt-get install//' -e 's/&&.*//' -e 's/\\$//' <<<"$inst" | tr ' ' '\n' | grep -v '^-' | grep -v '^$' || true)
[ "$args" = "/tmp/deb/threadneedle_*.deb" ] || err "runtime stage: apt-get installs '$args', not only the package"
user=$(grep -E '^USER ' <<<"$runtime_stage" | tail -1 | awk '{print $2}')
case $user in "" | root | 0 | 0:*) err "runtime stage: runs as '${user:-root}', not an unprivileged user" ;; esac
grep -Eq '^CMD \[' <<<"$runtime_stage" || err "runtime stage: no default command"
sh -n "$repo/docker/sitl.sh" || err "docker/sitl.sh does not parse"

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
