#!/usr/bin/env bash
# Creates a DDS Security keystore in ROS 2's SROS2 layout with openssl, for plumbd and the
# participants that talk to it. Each enclave directory holds what one participant needs:
#   identity_ca.cert.pem  cert.pem  key.pem  permissions_ca.cert.pem  governance.p7s  permissions.p7s
# and is what `dds.security.enclave` (plumbd) and `--enclave` (plumb play / plumb echo) name.
#
# Usage: scripts/make_keystore.sh KEYSTORE_DIR [DOMAIN_ID]
#   PLUMB_SENSOR_TOPICS  input topics plumbd subscribes to and the player publishes
#                        (default: rt/velodyne_points rt/imu/data rt/livox/lidar rt/livox/imu
#                        rt/os_cloud_node/points)
#   PLUMB_OUTPUT_TOPICS  topics plumbd publishes and the viewer subscribes to
#                        (default: rt/plumb/odom rt/plumb/health rt/tf rt/plumb/cloud_registered)
#
# Enclaves (KEYSTORE_DIR/enclaves/NAME):
#   plumbd      subscribes to the sensor topics, publishes the outputs
#   player      publishes the sensor topics (plumb play)
#   viewer      subscribes to the outputs (plumb echo)
#   no_imu      a valid identity whose permissions allow publishing the lidar topics only, not IMU
#   expired     like player, but its identity certificate expired in 2021
#   tampered    like player, but its permissions.p7s was altered after signing
#   foreign_ca  like player, but its identity comes from a CA plumbd does not trust
#   foreign_perm like player, but its permissions are signed by a permissions CA plumbd does not
#               trust
# Governance: join access control on, unauthenticated participants refused, discovery and
# liveliness encrypted, RTPS messages signed, every topic with read/write access control and
# encrypted data. Both CAs and all keys are ECDSA P-256 (what PKI-DH accepts besides RSA-2048).
set -euo pipefail
out="${1:?usage: make_keystore.sh KEYSTORE_DIR [DOMAIN_ID]}"
domain="${2:-0}"
sensor_topics="${PLUMB_SENSOR_TOPICS:-rt/velodyne_points rt/imu/data rt/livox/lidar rt/livox/imu rt/os_cloud_node/points}"
output_topics="${PLUMB_OUTPUT_TOPICS:-rt/plumb/odom rt/plumb/health rt/tf rt/plumb/cloud_registered}"
# ROS 2 graph information every ROS 2 participant reads and writes.
graph_topic="ros_discovery_info"

command -v openssl > /dev/null || { echo "make_keystore: error: openssl not found" >&2; exit 1; }
mkdir -p "$out/public" "$out/private" "$out/enclaves" "$out/work"
work="$out/work"

# A self-signed ECDSA CA: make_ca NAME SUBJECT
make_ca() {
    openssl ecparam -name prime256v1 -genkey -noout -out "$out/private/$1.key.pem" 2> /dev/null
    openssl req -x509 -new -key "$out/private/$1.key.pem" -sha256 -days 3650 -subj "$2" \
        -out "$out/public/$1.cert.pem" 2> /dev/null
}

# An identity certificate signed by a CA with explicit validity (openssl ca accepts past dates):
# make_cert CA SUBJECT KEY_OUT CERT_OUT START END   (dates YYYYMMDDHHMMSSZ)
make_cert() {
    local ca="$1" subj="$2" key="$3" cert="$4" start="$5" end="$6"
    local db="$work/ca_$ca"
    mkdir -p "$db/new"
    [ -f "$db/index.txt" ] || : > "$db/index.txt"
    [ -f "$db/serial" ] || echo 1000 > "$db/serial"
    cat > "$db/ca.cnf" <<EOF
[ ca ]
default_ca = plumb_ca
[ plumb_ca ]
database = $db/index.txt
new_certs_dir = $db/new
serial = $db/serial
default_md = sha256
policy = policy_any
unique_subject = no
copy_extensions = none
x509_extensions = leaf
[ policy_any ]
commonName = supplied
organizationName = optional
[ leaf ]
basicConstraints = CA:FALSE
keyUsage = digitalSignature, keyAgreement
EOF
    openssl ecparam -name prime256v1 -genkey -noout -out "$key" 2> /dev/null
    openssl req -new -key "$key" -subj "$subj" -out "$work/req.csr" 2> /dev/null
    openssl ca -batch -config "$db/ca.cnf" -cert "$out/public/$ca.cert.pem" \
        -keyfile "$out/private/$ca.key.pem" -startdate "$start" -enddate "$end" \
        -in "$work/req.csr" -out "$cert" -notext 2> /dev/null
}

# S/MIME signature of an XML document, as SROS2 and the DDS Security spec expect.
sign() {  # sign CA IN OUT
    openssl smime -sign -text -in "$2" -out "$3" -signer "$out/public/$1.cert.pem" \
        -inkey "$out/private/$1.key.pem"
}

topics_xml() {
    local t
    for t in "$@"; do printf '            <topic>%s</topic>\n' "$t"; done
}

# permissions_xml NAME SUBJECT NOT_AFTER "PUBLISH TOPICS" "SUBSCRIBE TOPICS"
permissions_xml() {
    # shellcheck disable=SC2086
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$1">
      <subject_name>$2</subject_name>
      <validity>
        <not_before>2020-01-01T00:00:00</not_before>
        <not_after>$3</not_after>
      </validity>
      <allow_rule>
        <domains><id>$domain</id></domains>
        <publish>
          <topics>
$(topics_xml $4)
          </topics>
        </publish>
        <subscribe>
          <topics>
$(topics_xml $5)
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
}

make_ca identity_ca "/CN=plumb identity CA/O=plumb"
make_ca permissions_ca "/CN=plumb permissions CA/O=plumb"
make_ca foreign_identity_ca "/CN=foreign identity CA/O=elsewhere"
make_ca foreign_permissions_ca "/CN=foreign permissions CA/O=elsewhere"

cat > "$out/enclaves/governance.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id>$domain</id></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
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
EOF
sign permissions_ca "$out/enclaves/governance.xml" "$out/enclaves/governance.p7s"

valid_from=20200101000000Z
valid_to=20400101000000Z
lidar_topics=""
for t in $sensor_topics; do
    case "$t" in *imu*) ;; *) lidar_topics="$lidar_topics $t" ;; esac
done

# enclave NAME IDENTITY_CA PERMISSIONS_CA CERT_START CERT_END "PUBLISH" "SUBSCRIBE"
enclave() {
    local name="$1" ica="$2" pca="$3" d="$out/enclaves/$1"
    local subject="/CN=$name/O=plumb"
    mkdir -p "$d"
    make_cert "$ica" "$subject" "$d/key.pem" "$d/cert.pem" "$4" "$5"
    # Each participant trusts the CAs that signed its own identity and permissions, so even the
    # foreign ones pass their own local checks and it is plumbd that has to refuse them.
    cp "$out/public/$ica.cert.pem" "$d/identity_ca.cert.pem"
    cp "$out/public/$pca.cert.pem" "$d/permissions_ca.cert.pem"
    if [ "$pca" = permissions_ca ]; then
        cp "$out/enclaves/governance.p7s" "$d/governance.p7s"
    else
        sign "$pca" "$out/enclaves/governance.xml" "$d/governance.p7s"
    fi
    permissions_xml "$name" "CN=$name,O=plumb" "2040-01-01T00:00:00" "$6" "$7" > "$d/permissions.xml"
    sign "$pca" "$d/permissions.xml" "$d/permissions.p7s"
}

enclave plumbd identity_ca permissions_ca $valid_from $valid_to \
    "$output_topics $graph_topic" "$sensor_topics $graph_topic"
enclave player identity_ca permissions_ca $valid_from $valid_to \
    "$sensor_topics $graph_topic" "$graph_topic"
enclave viewer identity_ca permissions_ca $valid_from $valid_to \
    "$graph_topic" "$output_topics $graph_topic"
enclave no_imu identity_ca permissions_ca $valid_from $valid_to \
    "$lidar_topics $graph_topic" "$graph_topic"
enclave expired identity_ca permissions_ca 20200101000000Z 20210101000000Z \
    "$sensor_topics $graph_topic" "$graph_topic"
enclave tampered identity_ca permissions_ca $valid_from $valid_to \
    "$sensor_topics $graph_topic" "$graph_topic"
# Alter one signed byte of the content (the topic list), keeping the S/MIME structure intact.
sed -i '0,/<topic>rt\//s//<topic>rx\//' "$out/enclaves/tampered/permissions.p7s"
enclave foreign_ca foreign_identity_ca permissions_ca $valid_from $valid_to \
    "$sensor_topics $graph_topic" "$graph_topic"
enclave foreign_perm identity_ca foreign_permissions_ca $valid_from $valid_to \
    "$sensor_topics $graph_topic" "$graph_topic"
rm -rf "$work"
echo "keystore: $out (domain $domain; enclaves: $(ls "$out/enclaves" | grep -v governance | tr '\n' ' '))"
