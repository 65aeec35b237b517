#!/usr/bin/env bash
# Starts a throwaway PostgreSQL server for the store tests and prints its admin URL on stdout.
# Debian's `postgresql` package (installed by scripts/install-deps.sh) provides the binaries; the
# cluster lives in a fresh folder, on its own port, so it never touches a system cluster.
#   export ROBOQC_TEST_POSTGRES_URL="$(scripts/start-postgres.sh)"
# Stop it with: scripts/start-postgres.sh --stop
set -euo pipefail
port="${ROBOQC_TEST_POSTGRES_PORT:-55432}"
root="${ROBOQC_TEST_POSTGRES_DIR:-/tmp/roboqc-postgres-$port}"
bin="$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)"
if [ -z "$bin" ]; then
  echo "start-postgres: no PostgreSQL server binaries under /usr/lib/postgresql (apt-get install postgresql)" >&2
  exit 1
fi
as_postgres() {
  # From /: the postgres user may not be allowed into the caller's working directory.
  if [ "$(id -u)" = 0 ]; then (cd / && su postgres -s /bin/sh -c "$*"); else sh -c "$*"; fi
}
if [ "${1:-}" = "--stop" ]; then
  [ -d "$root/data" ] && as_postgres "$bin/pg_ctl -D $root/data -m fast -w stop" >&2 || true
  exit 0
fi
if [ -f "$root/data/postmaster.pid" ] && as_postgres "$bin/pg_ctl -D $root/data status" >/dev/null 2>&1; then
  echo "postgres://postgres@127.0.0.1:$port/postgres"
  exit 0
fi
rm -rf "$root"
mkdir -p "$root"
[ "$(id -u)" = 0 ] && chown postgres:postgres "$root"
# initdb refuses to run as root, hence `su postgres`; trust auth on a loopback-only socket.
as_postgres "$bin/initdb -D $root/data -U postgres --auth=trust -E UTF8" >"$root/initdb.log" 2>&1 || {
  cat "$root/initdb.log" >&2; exit 1; }
as_postgres "$bin/pg_ctl -D $root/data -l $root/server.log -w -o \"-p $port -k $root -c listen_addresses=127.0.0.1 -c fsync=off\" start" >&2 || {
  cat "$root/server.log" >&2; exit 1; }
echo "postgres://postgres@127.0.0.1:$port/postgres"
