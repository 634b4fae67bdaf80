#!/bin/sh
# Generates DDS Security material for eCompass (Fast DDS builtin plugins: builtin.PKI-DH,
# builtin.Access-Permissions, builtin.AES-GCM-GMAC). POSIX sh + openssl only.
#
#   make_security.sh OUTDIR [--domain N]... [--component NAME]... [--days D] [--force]
#
# OUTDIR layout (what `ecompass ... --security OUTDIR` reads):
#   ca.pem, ca.key                  the CA (EC prime256v1); identity CA = permissions CA
#   governance.xml, governance.p7s  domain rule: discovery, liveliness and topic data encrypted
#   NAME/cert.pem, NAME/key.pem     the component's identity, subject CN=NAME,O=eCompass,C=DE
#   NAME/permissions.xml, .p7s      the topics NAME may publish and subscribe on the domains:
#                                   reader, calibrator, fusion and tools only what they use
#                                   (publish_topics/subscribe_topics below); any other NAME
#                                   every ecompass/* and rt/ecompass/* (ROS 2) topic
# Defaults: components reader calibrator fusion tools; domains 0..232 (every DDS domain id);
# validity now .. now + 3650 days.
#
# Facts this relies on (measured, see /work/shared/PLATFORM.md "DDS Security"): documents are
# signed with `openssl smime -sign -text` (without -text participant creation fails), the
# permissions' subject_name follows the certificate's RFC 2253 order, validity covers the clock.
set -eu

prog=$(basename "$0")
die() { echo "$prog: error: $*" >&2; exit 1; }
usage() {
  cat >&2 <<EOF
usage: $prog OUTDIR [--domain N]... [--component NAME]... [--days D] [--force]
  OUTDIR            directory to create the material in (created if missing)
  --domain N        DDS domain id 0..232 the governance and permissions cover (repeatable;
                    default: all of 0..232)
  --component NAME  a component identity (repeatable; default: reader calibrator fusion tools)
  --days D          validity of certificates and permissions in days (default 3650)
  --force           replace an existing CA (and everything signed by it) in OUTDIR
EOF
  exit 2
}

outdir=""
domains=""
components=""
days=3650
force=0
while [ $# -gt 0 ]; do
  case "$1" in
    --domain)
      [ $# -ge 2 ] || die "--domain needs a value"
      case "$2" in ''|*[!0-9]*) die "--domain must be a domain id 0..232, got '$2'";; esac
      [ "$2" -le 232 ] || die "--domain must be a domain id 0..232, got '$2'"
      domains="$domains $2"; shift 2;;
    --component)
      [ $# -ge 2 ] || die "--component needs a value"
      case "$2" in
        ''|*[!A-Za-z0-9_-]*) die "--component must be a name of letters, digits, '_' or '-', got '$2'";;
      esac
      components="$components $2"; shift 2;;
    --days)
      [ $# -ge 2 ] || die "--days needs a value"
      case "$2" in ''|*[!0-9]*|0) die "--days must be a positive whole number, got '$2'";; esac
      days=$2; shift 2;;
    --force) force=1; shift;;
    -h|--help) usage;;
    -*) echo "$prog: error: unknown option '$1'" >&2; usage;;
    *)
      [ -z "$outdir" ] || die "only one OUTDIR allowed (got '$outdir' and '$1')"
      outdir=$1; shift;;
  esac
done
[ -n "$outdir" ] || usage
[ -n "$components" ] || components="reader calibrator fusion tools"
command -v openssl >/dev/null 2>&1 || die "openssl not found (Debian package: openssl)"

mkdir -p "$outdir" || die "cannot create $outdir"
outdir=$(cd "$outdir" && pwd) || die "cannot enter $outdir"
if [ -e "$outdir/ca.pem" ] || [ -e "$outdir/ca.key" ]; then
  [ "$force" = 1 ] || die "$outdir/ca.pem already exists; use --force to replace the CA and everything it signed"
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/make_security.XXXXXX") || die "cannot create a temporary directory"
trap 'rm -rf "$work"' EXIT
trap 'exit 130' INT TERM
umask 077  # keys readable by the owner only

# openssl's own messages go to a log that is shown when a step fails.
run() {
  what=$1; shift
  if ! "$@" >"$work/log" 2>&1; then
    cat "$work/log" >&2
    die "$what failed"
  fi
}

# Validity window (UTC) for the permissions: now .. now + days.
not_before=$(date -u +%Y-%m-%dT%H:%M:%S)
now_s=$(date -u +%s)
not_after=$(date -u -d "@$((now_s + days * 86400))" +%Y-%m-%dT%H:%M:%S 2>/dev/null) ||
  not_after=$(date -u -r "$((now_s + days * 86400))" +%Y-%m-%dT%H:%M:%S) ||
  die "cannot compute the validity end date"

# --- CA --------------------------------------------------------------------------------------
cat >"$work/ca.cnf" <<EOF
[ req ]
distinguished_name = dn
prompt = no
x509_extensions = v3_ca
[ dn ]
C = DE
O = eCompass
CN = eCompass DDS Security CA
[ v3_ca ]
basicConstraints = critical, CA:true
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid:always
EOF
run "CA key generation" openssl ecparam -name prime256v1 -genkey -noout -out "$work/ca.key"
run "CA certificate" openssl req -new -x509 -sha256 -key "$work/ca.key" -out "$work/ca.pem" \
  -days "$days" -config "$work/ca.cnf"

# --- governance ------------------------------------------------------------------------------
domains_xml() {
  if [ -z "$domains" ]; then
    printf '        <id_range><min>0</min><max>232</max></id_range>\n'
  else
    for d in $domains; do printf '        <id>%s</id>\n' "$d"; done
  fi
}

# One <topic_rule>: every topic matching $1 needs permission to read and write, and its
# discovery, liveliness, metadata and data are encrypted.
topic_rule_xml() {
  cat <<EOF
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
EOF
}

{
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- eCompass DDS Security governance, generated by make_security.sh on $not_before UTC.
     Only authenticated participants join; discovery, liveliness and the data and metadata of
     every ecompass/* topic are encrypted (AES-GCM); readers and writers need permission. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
EOF
  domains_xml
  cat <<EOF
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
EOF
  # The native topics, and the ROS 2 view (--ros2: rt/ecompass/imu, mag, heading, the reader's
  # raw ones, per sensor rt/ecompass/<sensor>/...), protected alike.
  topic_rule_xml "ecompass/*"
  topic_rule_xml "rt/ecompass/*"
  cat <<EOF
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
} >"$work/governance.xml"

sign() {  # sign XML P7S: S/MIME, clear text (-text is required by Fast DDS)
  run "signing $(basename "$1")" openssl smime -sign -text -in "$1" -out "$2" \
    -signer "$work/ca.pem" -inkey "$work/ca.key"
  run "verifying $(basename "$2")" openssl smime -verify -in "$2" -CAfile "$work/ca.pem" \
    -text -out /dev/null
}
sign "$work/governance.xml" "$work/governance.p7s"

# --- which topics each identity may publish and subscribe ------------------------------------
# Least privilege for the known components, following the topic plan (DESIGN.md): a compromised
# reader cannot forge headings, a fusion cannot inject raw samples, a tool only reads and sends
# calibration commands. An identity of another name (--component NAME) gets every ecompass/*
# topic, as a starting point to narrow by hand.
publish_topics() {
  case "$1" in
    # The ROS 2 topics (--ros2) end in the kind they carry, with or without a sensor level.
    reader) echo "ecompass/raw/mag ecompass/raw/accel ecompass/raw/gyro ecompass/raw/imu ecompass/status rt/ecompass/*imu_raw rt/ecompass/*mag_raw";;
    calibrator) echo "ecompass/calibration/mag ecompass/calibrated/mag ecompass/status";;
    fusion) echo "ecompass/heading ecompass/status rt/ecompass/*imu rt/ecompass/*mag rt/ecompass/*heading";;
    tools) echo "ecompass/calibration/command";;
    *) echo "ecompass/* rt/ecompass/*";;
  esac
}
subscribe_topics() {
  case "$1" in
    reader) echo "";;
    calibrator) echo "ecompass/raw/mag ecompass/raw/accel ecompass/raw/imu ecompass/calibration/command";;
    fusion) echo "ecompass/calibrated/mag ecompass/raw/accel ecompass/raw/gyro ecompass/raw/imu ecompass/calibration/mag";;
    *) echo "ecompass/* rt/ecompass/*";;
  esac
}
# A <publish> or <subscribe> element naming the topics; nothing when there are none (DENY).
topics_xml() {
  [ -n "$2" ] || return 0
  echo "        <$1>"
  echo "          <topics>"
  set -f  # a topic expression such as ecompass/* is not a file pattern
  for t in $2; do echo "            <topic>$t</topic>"; done
  set +f
  echo "          </topics>"
  echo "        </$1>"
}

# --- one identity and permissions per component ----------------------------------------------
serial=$now_s
for name in $components; do
  mkdir -p "$work/$name"
  cat >"$work/$name/req.cnf" <<EOF
[ req ]
distinguished_name = dn
prompt = no
[ dn ]
C = DE
O = eCompass
CN = $name
[ v3_id ]
basicConstraints = critical, CA:false
keyUsage = critical, digitalSignature, keyAgreement
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
EOF
  run "$name key generation" openssl ecparam -name prime256v1 -genkey -noout -out "$work/$name/key.pem"
  run "$name certificate request" openssl req -new -sha256 -key "$work/$name/key.pem" \
    -out "$work/$name/req.csr" -config "$work/$name/req.cnf"
  serial=$((serial + 1))
  run "$name certificate" openssl x509 -req -sha256 -in "$work/$name/req.csr" \
    -CA "$work/ca.pem" -CAkey "$work/ca.key" -set_serial "$serial" -days "$days" \
    -extfile "$work/$name/req.cnf" -extensions v3_id -out "$work/$name/cert.pem"
  run "$name certificate check" openssl verify -CAfile "$work/ca.pem" "$work/$name/cert.pem"
  # The subject exactly as the certificate states it, RFC 2253 order (CN first).
  subject=$(openssl x509 -in "$work/$name/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- eCompass DDS Security permissions of '$name', generated by make_security.sh. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="ecompass_$name">
      <subject_name>$subject</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
      <allow_rule>
        <domains>
EOF
    domains_xml | sed 's/^/  /'
    cat <<EOF
        </domains>
EOF
    topics_xml publish "$(publish_topics "$name")"
    topics_xml subscribe "$(subscribe_topics "$name")"
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } >"$work/$name/permissions.xml"
  sign "$work/$name/permissions.xml" "$work/$name/permissions.p7s"
  rm -f "$work/$name/req.csr" "$work/$name/req.cnf"
done

# --- install: everything was made in $work, so a failure above leaves OUTDIR untouched ---------
if [ "$force" = 1 ]; then
  rm -f "$outdir/ca.pem" "$outdir/ca.key" "$outdir/governance.xml" "$outdir/governance.p7s"
fi
for f in ca.pem ca.key governance.xml governance.p7s; do
  cp "$work/$f" "$outdir/$f" || die "cannot write $outdir/$f"
done
chmod 644 "$outdir/ca.pem" "$outdir/governance.xml" "$outdir/governance.p7s"
for name in $components; do
  mkdir -p "$outdir/$name" || die "cannot create $outdir/$name"
  for f in cert.pem key.pem permissions.xml permissions.p7s; do
    cp "$work/$name/$f" "$outdir/$name/$f" || die "cannot write $outdir/$name/$f"
  done
  chmod 644 "$outdir/$name/cert.pem" "$outdir/$name/permissions.xml" "$outdir/$name/permissions.p7s"
done
chmod 755 "$outdir" 2>/dev/null || true
for name in $components; do chmod 755 "$outdir/$name" 2>/dev/null || true; done

echo "DDS Security material in $outdir (valid until $not_after UTC):"
echo "  CA: ca.pem (keep ca.key offline)   governance: governance.p7s"
for name in $components; do echo "  $name: $name/cert.pem $name/key.pem $name/permissions.p7s"; done
echo "Run components with: --security $outdir   (or ECOMPASS_SECURITY=$outdir)"
