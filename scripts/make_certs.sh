#!/usr/bin/env bash
# DDS Security credentials for threadneedle (Fast DDS builtin plugins PKI-DH, Access-Permissions,
# AES-GCM-GMAC). Creates in OUT_DIR:
#   ca.pem, ca.key                    the CA (ECDSA P-256) that issues identities and signs governance and
#                                     permissions (identity CA = permissions CA); ca.key never leaves the
#                                     machine that runs this (the daemons need only ca.pem)
#   <id>.pem, <id>.key                one identity per participant: tn-driver, tn-mapper, tn-planner,
#                                     tn-tracker (the daemons), tn-spy (ground-station spy: read only),
#                                     tn-gcs (ground station that may send missions)
#   governance.xml/.smime             domains 0-232: no unauthenticated participant, join, read and write
#                                     access control on every topic, discovery, liveliness and data encrypted
#   <id>.permissions.xml/.smime       what each identity may publish and subscribe (default DENY): each
#                                     daemon publishes only its own topics (+ tn/heartbeat), reads only its
#                                     inputs; tn-spy reads everything and publishes nothing
# The files are what config/dds/threadneedle-secure.xml and tn::transport expect in the security
# directory ($TN_DDS_SECURITY_DIR, default: security/ next to the profile file).
#   make_certs.sh OUT_DIR [--days N] [--force] [--ca-name NAME]
# --ca-name gives the CA another subject (tests make a second, foreign CA with it). Existing files are
# kept unless --force. Keys are mode 0600 (0640 with group threadneedle when that group exists).
set -euo pipefail
set -f  # no globbing: topic expressions such as * are data here
out="" days=3650 force=0 ca_name="threadneedle CA"
while [ $# -gt 0 ]; do
  case "$1" in
    --days) days=$2; shift 2 ;;
    --force) force=1; shift ;;
    --ca-name) ca_name=$2; shift 2 ;;
    -h | --help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "make_certs: unknown option '$1'" >&2; exit 2 ;;
    *) out=$1; shift ;;
  esac
done
[ -n "$out" ] || { echo "make_certs: usage: make_certs.sh OUT_DIR [--days N] [--force] [--ca-name NAME]" >&2; exit 2; }
[[ $days =~ ^[1-9][0-9]*$ ]] || { echo "make_certs: --days '$days' is not a positive number of days" >&2; exit 2; }
command -v openssl >/dev/null || { echo "make_certs: openssl not found (Debian package openssl)" >&2; exit 1; }
mkdir -p "$out"
if [ -e "$out/ca.pem" ] && [ "$force" != 1 ]; then
  echo "make_certs: $out/ca.pem exists; keeping the credentials in $out (--force to make new ones)"
  exit 0
fi
umask 077
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
org=threadneedle

# Publish / subscribe of each identity (topics of libs/transport/include/tn/transport/topics.hpp).
declare -A pub sub
pub[tn-driver]="tn/clock tn/imu tn/odometry tn/ground_truth tn/lidar/points tn/sim/contact tn/heartbeat"
sub[tn-driver]="tn/control"
pub[tn-mapper]="tn/map tn/heartbeat"
sub[tn-mapper]="tn/lidar/points tn/odometry tn/imu tn/clock"
pub[tn-planner]="tn/trajectory tn/planner/status tn/heartbeat"
sub[tn-planner]="tn/map tn/odometry tn/mission tn/clock"
pub[tn-tracker]="tn/control tn/heartbeat"
sub[tn-tracker]="tn/trajectory tn/odometry tn/imu tn/clock tn/heartbeat"
pub[tn-spy]=""
# Fast DDS matches topic expressions with fnmatch(FNM_PATHNAME): '*' does not cross a '/', so
# "everything" is '*', '*/*' and '*/*/*' (our topics have at most two slashes).
all_topics="* */* */*/*"
sub[tn-spy]=$all_topics
pub[tn-gcs]="tn/mission"
sub[tn-gcs]=$all_topics
ids=(tn-driver tn-mapper tn-planner tn-tracker tn-spy tn-gcs)

# ---- CA
openssl ecparam -name prime256v1 -genkey -noout -out "$out/ca.key"
openssl req -new -x509 -sha256 -key "$out/ca.key" -out "$out/ca.pem" -days "$days" \
  -subj "/O=$org/CN=$ca_name" -addext "basicConstraints=critical,CA:TRUE" \
  -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" 2>/dev/null

# ---- identities
for id in "${ids[@]}"; do
  openssl ecparam -name prime256v1 -genkey -noout -out "$out/$id.key"
  openssl req -new -sha256 -key "$out/$id.key" -out "$tmp/$id.csr" -subj "/O=$org/CN=$id" 2>/dev/null
  printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' >"$tmp/ext"
  openssl x509 -req -sha256 -in "$tmp/$id.csr" -CA "$out/ca.pem" -CAkey "$out/ca.key" -CAcreateserial \
    -CAserial "$tmp/ca.srl" -out "$out/$id.pem" -days "$days" -extfile "$tmp/ext" 2>/dev/null
done

sign() {  # sign FILE.xml -> FILE.smime (S/MIME, signed by the CA: what Access-Permissions verifies)
  openssl smime -sign -in "$1" -text -out "${1%.xml}.smime" -signer "$out/ca.pem" -inkey "$out/ca.key"
}

# ---- governance
cat >"$out/governance.xml" <<GOV
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
$(for expr in $all_topics; do cat <<RULE
        <topic_rule>
          <topic_expression>$expr</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
RULE
done)
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
GOV
sign "$out/governance.xml"

# ---- permissions
not_before=$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 day')
not_after=$(date -u +%Y-%m-%dT%H:%M:%S -d "+$days days")
topics_xml() { for t in $1; do printf '            <topic>%s</topic>\n' "$t"; done; }
for id in "${ids[@]}"; do
  {
    cat <<PERM
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$id">
      <subject_name>CN=$id,O=$org</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
PERM
    if [ -n "${pub[$id]}" ]; then
      printf '        <publish>\n          <topics>\n%s\n          </topics>\n        </publish>\n' "$(topics_xml "${pub[$id]}")"
    fi
    if [ -n "${sub[$id]}" ]; then
      printf '        <subscribe>\n          <topics>\n%s\n          </topics>\n        </subscribe>\n' "$(topics_xml "${sub[$id]}")"
    fi
    cat <<PERM
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
PERM
  } >"$out/$id.permissions.xml"
  sign "$out/$id.permissions.xml"
done

set +f
# Self-check, as Fast DDS will check them (PKCS7_verify of the documents needs the CA's
# digitalSignature key usage; a failure there makes participant creation fail without a reason).
for f in "$out"/*.smime; do
  openssl smime -verify -in "$f" -CAfile "$out/ca.pem" -text -out /dev/null 2>/dev/null ||
    { echo "make_certs: $f does not verify against $out/ca.pem" >&2; exit 1; }
done
for id in "${ids[@]}"; do
  openssl verify -CAfile "$out/ca.pem" "$out/$id.pem" >/dev/null ||
    { echo "make_certs: $out/$id.pem does not verify against $out/ca.pem" >&2; exit 1; }
done

chmod 0644 "$out"/*.pem "$out"/*.xml "$out"/*.smime
chmod 0600 "$out"/*.key
if getent group threadneedle >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  for id in "${ids[@]}"; do chgrp threadneedle "$out/$id.key" && chmod 0640 "$out/$id.key"; done
fi
echo "make_certs: CA '$ca_name', ${#ids[@]} identities (${ids[*]}), governance and permissions in $out"
