#!/bin/sh
# Builds the DDS-Security PKI of one coating cell with openssl (Debian's): two certificate
# authorities, one identity per participant, the signed governance and per-role signed permissions.
# Every participant gets a folder of its own that `--security DIR` takes and that is copied, alone,
# to the PC that runs it. docs/security.md explains the files, the roles and certificate rotation.
#
#   deploy/security/make-pki.sh [--identity NAME:ROLE]... [--domains MIN-MAX] [--days N]
#                               [--renew NAME|all] [--org NAME] OUT
#
# Roles: service and coordinator (write jobs, tasks, assignments; answer clients), worker (read
# jobs, tasks and assignments; write results and its status), client (write requests and cancels;
# read progress and results). Identities made always: service, coordinator, worker-1, worker-2,
# client.
#
# Idempotent: what exists is kept (CA keys, identity keys and certificates); a document is signed
# again only when its text changed (a new role, other domains), and an identity is issued again
# only when asked (--renew) or when its certificate no longer verifies against the CA or expires
# within 30 days. Private keys are mode 0600, the folders 0700.
set -eu
umask 077

usage() {
  sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

identities="service:service coordinator:coordinator worker-1:worker worker-2:worker client:client"
# 0-230: Cyclone DDS 0.10 refuses a governance or permissions document naming a domain above
# 230 ("Can not parse governance file"); Fast DDS stops at 232.
domains="0-230"
days=730
renew=""
org="sprayplan"
out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --identity) [ $# -ge 2 ] || usage; identities="$identities $2"; shift 2 ;;
    --domains) [ $# -ge 2 ] || usage; domains="$2"; shift 2 ;;
    --days) [ $# -ge 2 ] || usage; days="$2"; shift 2 ;;
    --renew) [ $# -ge 2 ] || usage; renew="$renew $2"; shift 2 ;;
    --org) [ $# -ge 2 ] || usage; org="$2"; shift 2 ;;
    -h|--help) usage ;;
    -*) echo "make-pki.sh: unknown option $1" >&2; usage ;;
    *) [ -z "$out" ] || usage; out="$1"; shift ;;
  esac
done
[ -n "$out" ] || usage
command -v openssl >/dev/null || { echo "make-pki.sh: openssl is not installed (apt-get install openssl)" >&2; exit 4; }
case "$days" in ''|*[!0-9]*) echo "make-pki.sh: --days must be a whole number of days" >&2; exit 2 ;; esac
dmin=${domains%-*}; dmax=${domains#*-}
case "$dmin$dmax" in ''|*[!0-9]*) echo "make-pki.sh: --domains must be MIN-MAX, e.g. 0-230" >&2; exit 2 ;; esac
if [ "$dmin" -gt "$dmax" ] || [ "$dmax" -gt 232 ]; then echo "make-pki.sh: --domains must lie in 0-232 (0-230 for Cyclone DDS peers), MIN <= MAX" >&2; exit 2; fi
case "$org" in *[!A-Za-z0-9._-]*|'') echo "make-pki.sh: --org may hold letters, digits, '.', '_' and '-' only" >&2; exit 2 ;; esac

mkdir -p "$out/ca"
chmod 700 "$out" "$out/ca"
ca="$out/ca"

# Writes $2 to the file $1 only when it differs, and says whether it did (exit 0 = changed).
replace_if_changed() {
  if [ -f "$1" ] && printf '%s\n' "$2" | cmp -s - "$1"; then return 1; fi
  printf '%s\n' "$2" >"$1.tmp" && mv "$1.tmp" "$1"
  return 0
}

new_key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1" 2>/dev/null; chmod 600 "$1"; }

make_ca() {  # name subject key-usage
  if [ ! -f "$ca/$1.pem" ] || [ ! -f "$ca/$1.key" ]; then
    new_key "$ca/$1.key"
    openssl req -new -x509 -sha256 -days $((days * 5)) -key "$ca/$1.key" -subj "$2" \
      -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,$3" \
      -out "$ca/$1.pem" 2>/dev/null
    echo "make-pki.sh: made the $1 ($2)"
  fi
  chmod 600 "$ca/$1.key"
  chmod 644 "$ca/$1.pem"
}
make_ca identity_ca "/O=$org/CN=$org identity CA" keyCertSign,cRLSign
# The permissions CA signs the governance and permissions itself (S/MIME): OpenSSL's S/MIME
# verification, which the DDS-Security plugins use, wants digitalSignature in its key usage.
make_ca permissions_ca "/O=$org/CN=$org permissions CA" keyCertSign,cRLSign,digitalSignature

sign() {  # in out: S/MIME, the form the DDS-Security built-in plugins read
  openssl smime -sign -in "$1" -text -out "$2.tmp" -signer "$ca/permissions_ca.pem" -inkey "$ca/permissions_ca.key" \
    && mv "$2.tmp" "$2"
}

governance=$(cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<!-- sprayplan cell governance: only authenticated participants join; discovery, liveliness,
     every RTPS message and every topic's data are encrypted (AES-GCM), reads and writes checked
     against each participant's permissions. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170801/omg_shared_ca_domain_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
)
if replace_if_changed "$out/governance.xml" "$governance" || [ ! -f "$out/governance.p7s" ]; then
  sign "$out/governance.xml" "$out/governance.p7s"
  echo "make-pki.sh: signed the governance (domains $dmin-$dmax)"
fi
chmod 644 "$out/governance.xml" "$out/governance.p7s"

topics() {  # one <topic> per name
  for t in "$@"; do printf '            <topic>sprayplan/%s</topic>\n' "$t"; done
}
role_rules() {  # role -> the allow rule's publish and subscribe lists
  case "$1" in
    service|coordinator)
      pub="job task assignment job_status job_progress job_result"
      sub="result worker_status job_request job_cancel" ;;
    worker)
      pub="result worker_status"
      sub="job task assignment job_status" ;;
    client)
      pub="job_request job_cancel"
      sub="job_progress job_result" ;;
    *) return 1 ;;
  esac
  # shellcheck disable=SC2086
  printf '        <publish>\n          <topics>\n%s\n          </topics>\n        </publish>\n' "$(topics $pub)"
  # shellcheck disable=SC2086
  printf '        <subscribe>\n          <topics>\n%s\n          </topics>\n        </subscribe>\n' "$(topics $sub)"
}

wants_renew() {
  for r in $renew; do [ "$r" = "$1" ] || [ "$r" = all ] && return 0; done
  return 1
}

# Last wins: --identity worker-1:coordinator gives the default worker-1 another role.
reversed=""
for spec in $identities; do reversed="$spec $reversed"; done
seen=" "
for spec in $reversed; do
  name=${spec%%:*}; role=${spec#*:}
  case "$name" in ''|*[!A-Za-z0-9._-]*|ca) echo "make-pki.sh: identity name '$name' must be letters, digits, '.', '_' or '-' (and not 'ca')" >&2; exit 2 ;; esac
  role_rules "$role" >/dev/null || { echo "make-pki.sh: identity $name: unknown role '$role' (service, coordinator, worker or client)" >&2; exit 2; }
  case "$seen" in *" $name "*) continue ;; esac
  seen="$seen$name "
  d="$out/$name"
  mkdir -p "$d"
  chmod 700 "$d"
  subject="/O=$org/CN=$name"
  reissue=no
  if [ ! -f "$d/key.pem" ] || [ ! -f "$d/cert.pem" ] || wants_renew "$name"; then reissue=yes
  elif ! openssl verify -CAfile "$ca/identity_ca.pem" "$d/cert.pem" >/dev/null 2>&1; then reissue=yes
  elif ! openssl x509 -in "$d/cert.pem" -noout -checkend $((30 * 86400)) >/dev/null 2>&1; then reissue=yes
  fi
  if [ $reissue = yes ]; then
    new_key "$d/key.pem.new"
    openssl req -new -sha256 -key "$d/key.pem.new" -subj "$subject" -out "$d/cert.csr" 2>/dev/null
    printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' >"$d/cert.ext"
    openssl x509 -req -sha256 -days "$days" -in "$d/cert.csr" -CA "$ca/identity_ca.pem" -CAkey "$ca/identity_ca.key" \
      -set_serial "0x$(openssl rand -hex 16)" -extfile "$d/cert.ext" -out "$d/cert.pem.new" 2>/dev/null
    rm -f "$d/cert.csr" "$d/cert.ext"
    mv "$d/key.pem.new" "$d/key.pem"
    mv "$d/cert.pem.new" "$d/cert.pem"
    echo "make-pki.sh: issued $name ($role) for $days days"
  fi
  # The grant's validity: from the certificate's start to its end, in the permissions' UTC form.
  not_before=$(date -u -d "$(openssl x509 -in "$d/cert.pem" -noout -startdate | cut -d= -f2)" +%Y-%m-%dT%H:%M:%S)
  not_after=$(date -u -d "$(openssl x509 -in "$d/cert.pem" -noout -enddate | cut -d= -f2)" +%Y-%m-%dT%H:%M:%S)
  permissions=$(cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<!-- sprayplan permissions of $name, role $role: what it may publish and subscribe to; the rest is denied. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>CN=$name,O=$org</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
$(role_rules "$role")
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
)
  if replace_if_changed "$d/permissions.xml" "$permissions" || [ ! -f "$d/permissions.p7s" ]; then
    sign "$d/permissions.xml" "$d/permissions.p7s"
    echo "make-pki.sh: signed the permissions of $name ($role)"
  fi
  for f in identity_ca.pem permissions_ca.pem; do
    cmp -s "$ca/$f" "$d/$f" 2>/dev/null || cp "$ca/$f" "$d/$f"
  done
  cmp -s "$out/governance.p7s" "$d/governance.p7s" 2>/dev/null || cp "$out/governance.p7s" "$d/governance.p7s"
  chmod 600 "$d/key.pem"
  chmod 644 "$d/cert.pem" "$d/identity_ca.pem" "$d/permissions_ca.pem" "$d/governance.p7s" "$d/permissions.xml" "$d/permissions.p7s"
done
