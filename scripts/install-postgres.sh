#!/usr/bin/env bash
# The PostgreSQL server the tests start a throwaway cluster of (tests/postgres.py): Debian's
# package, installed with apt when no initdb is here. roll itself needs no server.
set -euo pipefail
if compgen -G "/usr/lib/postgresql/*/bin/initdb" >/dev/null || command -v initdb >/dev/null; then
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "install-postgres: no PostgreSQL server here; install Debian's postgresql package (as root)" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends postgresql
