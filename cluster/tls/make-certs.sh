#!/usr/bin/env bash
# A private certificate authority and one certificate for the cluster's nodes, for
# tls/dask-tls.yaml: ./make-certs.sh [DIR] (default /etc/sandpic/tls). Keep the keys private.
set -euo pipefail
dir="${1:-/etc/sandpic/tls}"
mkdir -p "$dir" && cd "$dir"
openssl req -x509 -newkey rsa:3072 -nodes -days 365 -subj "/CN=sandpic-ca" \
    -keyout ca-key.pem -out ca.pem
openssl req -newkey rsa:3072 -nodes -subj "/CN=sandpic-node" -keyout node-key.pem -out node.csr
openssl x509 -req -in node.csr -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days 365 \
    -out node.pem
rm node.csr
chmod 600 ca-key.pem node-key.pem
echo "made $dir/ca.pem, node.pem, node-key.pem"
