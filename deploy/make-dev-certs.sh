#!/usr/bin/env bash
# Development certificates for sightline-server and its clients (docs/security.md):
#   make-dev-certs.sh DIR [TENANT/NAME ...]
# creates in DIR (made if missing, files readable by the owner only):
#   ca.pem, ca.key               a development CA (10 years; keep ca.key away from the servers)
#   server.pem, server.key       the server, SAN DNS:localhost, IP:127.0.0.1 (plus $SERVER_SANS,
#                                e.g. SERVER_SANS="DNS:mapper.lan,IP:10.0.0.5")
#   client-TENANT-NAME.pem/.key  one client certificate per TENANT/NAME (default default/robot-1)
#                                with SAN URI spiffe://TENANT/NAME: the server binds the
#                                client's tokens to TENANT
# An existing CA in DIR is reused, so more clients can be added later. Needs openssl.
# For production, use your own CA and keep the same SAN layout.
set -euo pipefail

usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; }
[[ $# -ge 1 ]] || { usage >&2; exit 2; }
[[ $1 == -h || $1 == --help ]] && { usage; exit 0; }
command -v openssl >/dev/null || { echo "make-dev-certs.sh: openssl is not installed" >&2; exit 1; }
dir=$1
shift
clients=("$@")
[[ ${#clients[@]} -gt 0 ]] || clients=(default/robot-1)
for c in "${clients[@]}"; do
  [[ $c =~ ^[A-Za-z0-9_][A-Za-z0-9._-]{0,63}/[A-Za-z0-9_][A-Za-z0-9._-]{0,63}$ ]] ||
    { echo "make-dev-certs.sh: '$c' is not TENANT/NAME (letters, digits, . _ -)" >&2; exit 2; }
done
mkdir -p "$dir"
umask 077
cd "$dir"

key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

# sign NAME SUBJECT EXTENSIONS: NAME.key, a CSR, and NAME.pem signed by the CA for 825 days.
sign() {
  local name=$1 subject=$2 ext=$3
  key "$name.key"
  openssl req -new -key "$name.key" -subj "$subject" -out "$name.csr"
  printf '%s\n' "$ext" > "$name.ext"
  openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca.key -CAcreateserial -days 825 \
    -sha256 -extfile "$name.ext" -out "$name.pem" 2>/dev/null
  rm -f "$name.csr" "$name.ext"
}

if [[ ! -f ca.pem || ! -f ca.key ]]; then
  key ca.key
  openssl req -x509 -new -key ca.key -sha256 -days 3650 -subj "/CN=Sightline development CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out ca.pem
fi
sans="DNS:localhost,IP:127.0.0.1${SERVER_SANS:+,$SERVER_SANS}"
sign server "/CN=sightline-server" "basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature,keyEncipherment
extendedKeyUsage=serverAuth
subjectAltName=$sans"
for c in "${clients[@]}"; do
  tenant=${c%%/*} name=${c#*/}
  sign "client-$tenant-$name" "/CN=$name/O=$tenant" "basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature,keyEncipherment
extendedKeyUsage=clientAuth
subjectAltName=URI:spiffe://$tenant/$name"
done
chmod 0644 ca.pem server.pem client-*.pem
echo "make-dev-certs.sh: CA, server (${sans}) and ${#clients[@]} client certificate(s) in $PWD"
