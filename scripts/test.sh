#!/usr/bin/env bash
# The test command: sets up .venv when missing, then runs the whole pytest suite with an isolated
# ROS_DOMAIN_ID and loopback-only DDS discovery. Extra arguments go to pytest.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
./scripts/setup.sh >/dev/null
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Graph tests use ROS_DOMAIN_ID + 1 .. + 9, one domain per graph they start. Without a ROS_DOMAIN_ID
# the run takes one of the 22 blocks 10, 20, .. 220 that no other test run on this machine holds: a
# lock file per block in TMPDIR, held (fd 9) while this script and pytest live (the node processes
# pytest starts do not inherit it).
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  first=$(( $$ % 22 )) ROS_DOMAIN_ID=""
  if command -v flock >/dev/null; then
    for i in $(seq 0 21); do
      base=$(( 10 * ((first + i) % 22) + 10 ))
      lock="${TMPDIR:-/tmp}/hexapod_hormone_domains_$base.lock"
      { exec 9>>"$lock"; } 2>/dev/null || continue   # not writable (another user's file, a read-only TMPDIR)
      if flock -n 9; then ROS_DOMAIN_ID=$base; break; fi
      exec 9>&-
    done
    [ -n "$ROS_DOMAIN_ID" ] || echo "test.sh: every domain block is held by another test run: sharing one" >&2
  fi
  ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 10 * first + 10 ))}"
fi
export ROS_DOMAIN_ID
export PYTHONDONTWRITEBYTECODE=1
echo "test.sh: ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
set +e
.venv/bin/python -m pytest -q "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "test.sh: pytest collected no tests: treated as a failure" >&2
  exit 1
fi
exit "$rc"
