#!/usr/bin/env bash
# The test command: sets up .venv when missing, then runs the whole pytest suite with an isolated
# ROS_DOMAIN_ID and loopback-only DDS discovery. Extra arguments go to pytest.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
./scripts/setup.sh >/dev/null
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Graph tests use ROS_DOMAIN_ID + 1 .. + 9, one domain per graph they start.
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 10 * ($$ % 20) + 10 ))}"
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
