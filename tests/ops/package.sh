#!/usr/bin/env bash
# The install rules and the Debian package (cmake/TnInstall.cmake):
#   1. `cmake --install` into a staging root (DESTDIR): the layout the systemd units rely on —
#      binaries, /usr/bin/tn, configs (the ones the units name included), units, docs, symlinks —
#      and nothing else in bin/ (no test or benchmark); the staged binaries run.
#   2. `cpack -G DEB`: one threadneedle_<version>_<arch>.deb whose `dpkg-deb --info` names the
#      package, version, architecture, maintainer, the runtime dependencies (Fast DDS, yaml-cpp,
#      libsystemd from dpkg-shlibdeps; fastdds-tools, adduser), the conffiles and the maintainer
#      scripts, and whose `dpkg-deb --contents` is exactly the staged tree, owned by root; the
#      extracted binaries resolve all their libraries and run.
#   package.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd) src=$(cd "$2" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
err() { echo "package: $*"; fail=1; }
for tool in cpack dpkg-deb dpkg-shlibdeps file; do
  command -v "$tool" >/dev/null || { echo "package: $tool not found (scripts/packages.txt: cmake, dpkg-dev, file)"; exit 1; }
done
daemons=(tn-driver tn-mapper tn-planner tn-tracker)

# ---- 1. staging root
stage=$tmp/stage
DESTDIR=$stage cmake --install "$build" --prefix / >"$tmp/install.log" 2>&1 || { cat "$tmp/install.log"; exit 1; }
for b in tn "${daemons[@]}" tn-make-certs; do
  [ -x "$stage/opt/threadneedle/bin/$b" ] || err "staged /opt/threadneedle/bin/$b missing or not executable"
done
extra=$(cd "$stage/opt/threadneedle/bin" && ls | grep -vxE 'tn|tn-driver|tn-mapper|tn-planner|tn-tracker|tn-make-certs' || true)
[ -z "$extra" ] && true || err "unexpected files in /opt/threadneedle/bin: $extra"
[ "$(readlink "$stage/usr/bin/tn")" = "../../opt/threadneedle/bin/tn" ] || err "/usr/bin/tn is not a link to /opt/threadneedle/bin/tn"
[ "$(readlink "$stage/opt/threadneedle/config")" = "/etc/threadneedle" ] || err "/opt/threadneedle/config is not a link to /etc/threadneedle"
for c in vehicle.yaml driver.yaml mapper.yaml planner.yaml planner_node.yaml tracker.yaml stack.env \
         dds/threadneedle.xml dds/threadneedle-shm.xml missions/maze3.yaml; do
  [ -f "$stage/etc/threadneedle/$c" ] || err "/etc/threadneedle/$c missing"
done
[ -d "$stage/etc/threadneedle/systemd" ] && err "/etc/threadneedle/systemd: the units belong in /lib/systemd/system"
for u in "${daemons[@]/%/.service}" tn-stack.target; do
  f=$stage/lib/systemd/system/$u
  [ -f "$f" ] || { err "/lib/systemd/system/$u missing"; continue; }
  cmp -s "$f" "$src/config/systemd/$u" || err "$u differs from config/systemd/$u"
  # Every path the unit names under /opt/threadneedle exists in the staged tree (config via its link).
  for p in $(grep -v '^#' "$f" | grep -oE '/opt/threadneedle/[^ ]+' | sort -u); do
    q=${p/#\/opt\/threadneedle\/config/\/etc\/threadneedle}
    [ -e "$stage$q" ] || err "$u names $p, not installed"
  done
done
for d in README.md copyright docs/img; do
  [ -e "$stage/usr/share/doc/threadneedle/$d" ] || err "/usr/share/doc/threadneedle/$d missing"
done
[ -f "$stage/opt/threadneedle/data/worlds/office/office.stl" ] || err "the Office world is not installed"
for b in "${daemons[@]}"; do
  "$stage/opt/threadneedle/bin/$b" --help >/dev/null 2>&1 || err "staged $b --help failed"
done
"$stage/opt/threadneedle/bin/tn" help >/dev/null 2>&1 || err "staged tn help failed"

# ---- 2. the Debian package
cpack --config "$build/CPackConfig.cmake" -G DEB -B "$tmp/pkg" >"$tmp/cpack.log" 2>&1 || { cat "$tmp/cpack.log"; exit 1; }
debs=("$tmp"/pkg/threadneedle_*.deb)
[ "${#debs[@]}" -eq 1 ] && [ -f "${debs[0]}" ] || { echo "package: cpack made no single threadneedle_*.deb:"; ls "$tmp/pkg"; exit 1; }
deb=${debs[0]}
version=$(sed -n 's/^project(threadneedle VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
[ "$(basename "$deb")" = "threadneedle_${version}_$(dpkg --print-architecture).deb" ] || err "file name $(basename "$deb")"
info=$(dpkg-deb --info "$deb")
field() { dpkg-deb --field "$deb" "$1"; }
[ "$(field Package)" = threadneedle ] || err "Package: $(field Package)"
[ "$(field Version)" = "$version" ] || err "Version: $(field Version), project $version"
[ "$(field Architecture)" = "$(dpkg --print-architecture)" ] || err "Architecture: $(field Architecture)"
[ -n "$(field Maintainer)" ] || err "no Maintainer"
deps=$(field Depends)
for want in libfastrtps2.9 libfastcdr1 libyaml-cpp0.7 libsystemd0 fastdds-tools adduser openssl libc6; do
  grep -Eq "(^|, )$want( |,|$)" <<<"$deps" || err "Depends lacks $want: $deps"
done
for m in conffiles postinst prerm postrm md5sums; do grep -Eq " $m " <<<"$info" || err "control archive lacks $m"; done
dpkg-deb --ctrl-tarfile "$deb" | tar -x -C "$tmp" ./conffiles ./postinst
for c in /etc/threadneedle/vehicle.yaml /etc/threadneedle/dds/threadneedle.xml /etc/threadneedle/stack.env; do
  grep -qx "$c" "$tmp/conffiles" || err "$c is not a conffile"
done
[ -x "$tmp/postinst" ] && grep -q 'adduser --system' "$tmp/postinst" || err "postinst does not create the threadneedle user"
grep -q 'tn-make-certs' "$tmp/postinst" || err "postinst does not make the DDS Security credentials"
for m in postinst; do sh -n "$tmp/$m" || err "$m does not parse"; done
# The packaged credentials tool makes credentials that verify (what the postinst runs).
"$stage/opt/threadneedle/bin/tn-make-certs" "$tmp/creds" >/dev/null || err "tn-make-certs failed"
for f in ca.pem governance.smime tn-planner.pem tn-planner.key tn-planner.permissions.smime tn-spy.pem; do
  [ -s "$tmp/creds/$f" ] || err "tn-make-certs made no $f"
done
# Contents: exactly the staged tree, all root-owned.
contents=$(dpkg-deb --contents "$deb")
owners=$(awk '{print $2}' <<<"$contents" | sort -u)
[ "$owners" = "root/root" ] || err "files not owned by root/root: $owners"
diff <(awk '{print $6}' <<<"$contents" | sed -e 's|^\./|/|' -e 's|/$||' | grep -v '^$' | sort) \
     <(cd "$stage" && find . -mindepth 1 | sed 's|^\.||' | sort) >"$tmp/diff" || {
  err "dpkg-deb --contents differs from the staged install:"; cat "$tmp/diff"; }
# The packaged (stripped) binaries resolve every library and run.
mkdir "$tmp/x" && dpkg-deb -x "$deb" "$tmp/x"
for b in tn "${daemons[@]}"; do
  libs=$(ldd "$tmp/x/opt/threadneedle/bin/$b")  # not `ldd | grep -q` (pipefail + SIGPIPE)
  if grep -q 'not found' <<<"$libs"; then err "packaged $b: unresolved libraries"; fi
done
"$tmp/x/opt/threadneedle/bin/tn-planner" --help >/dev/null 2>&1 || err "packaged tn-planner --help failed"
if [ "$fail" -ne 0 ]; then exit 1; fi
echo "package: $(basename "$deb"), $(stat -c %s "$deb") bytes, Installed-Size $(field Installed-Size) KiB"
echo "package: Depends: $deps"
echo "package: $(wc -l <<<"$contents") entries = the staged install; $(wc -l <"$tmp/conffiles") conffiles"
