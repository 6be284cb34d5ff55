#!/usr/bin/env bash
# Start the whole hexapod_hormone graph (sim, six CPG nodes, gland, damage injector, recorder)
# with one parameters file, show a live status line, and write the run folder:
#   params.yaml (the merged parameters), record.csv (the experiment runner's columns),
#   summary.png (XY path, heading, H_C), logs/<node>.log.
# Ctrl-C / SIGTERM / SIGHUP (or the end of --duration) stops every process it started within 5 s;
# so does any other way this script ends (an error, another signal), though not a SIGKILL.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

usage() {
  cat <<EOF
usage: scripts/launch.sh [options]
  --mechanism M     ahm | iahm | tripod                  (default iahm)
  --duration S      sim seconds to run, 0 = until Ctrl-C  (default 60)
  --damage SCHED    timed damage "T:LEGS;..." or none    (default "30:R2,L3")
  --seed N          run seed                             (default from the config)
  --timing T        lockstep | realtime                  (default lockstep)
  --gui             open the PyBullet window
  --domain-id N     ROS_DOMAIN_ID for this run           (default: inherited, else 0)
  --config FILE     parameters file                      (default: the package's config/hexapod.yaml)
  --out DIR         run folder                           (default ./runs/<date>-<mechanism>)
  --record FILE     CSV record path                      (default <run folder>/record.csv)
  --set KEY=VALUE   any other config key, repeatable (e.g. --set hormone.gamma=0.001)
EOF
}

mechanism=iahm duration=60 damage="30:R2,L3" seed="" timing=lockstep gui=false
config="" out="" record="" sets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --gui) gui=true; shift; continue ;;
    -h|--help) usage; exit 0 ;;
    --mechanism|--duration|--damage|--seed|--timing|--domain-id|--config|--out|--record|--set)
      [ $# -ge 2 ] || { echo "launch.sh: option $1 needs a value" >&2; usage >&2; exit 2; } ;;
    *) echo "launch.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
  case "$1" in
    --mechanism) mechanism="$2" ;;
    --duration) duration="$2" ;;
    --damage) damage="$2" ;;
    --seed) seed="$2" ;;
    --timing) timing="$2" ;;
    --domain-id) export ROS_DOMAIN_ID="$2" ;;
    --config) config="$2" ;;
    --out) out="$2" ;;
    --record) record="$2" ;;
    --set) sets+=("$2") ;;
  esac
  shift 2
done
if ! [[ "$duration" =~ ^([0-9]+[.]?[0-9]*|[.][0-9]+)$ ]]; then
  echo "launch.sh: --duration must be a number of seconds (0 = until Ctrl-C), got '$duration'" >&2; exit 2
fi
[[ "$duration" =~ ^0*[.]?0*$ ]] && duration=0
[ "$damage" = none ] && damage=""
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

# How to start an executable: `ros2 run` when a ros2 CLI knows the package, else an installed
# prefix on AMENT_PREFIX_PATH, else this checkout's .venv (created on first use).
use_ros2=0 prefix="" python=""
if command -v ros2 >/dev/null 2>&1 && ros2 pkg prefix hexapod_hormone >/dev/null 2>&1; then
  use_ros2=1 prefix="$(ros2 pkg prefix hexapod_hormone)/lib/hexapod_hormone"
else
  IFS=: read -r -a prefixes <<< "${AMENT_PREFIX_PATH:-}"
  for p in "${prefixes[@]+"${prefixes[@]}"}"; do
    if [ -x "$p/lib/hexapod_hormone/sim_node" ]; then prefix="$p/lib/hexapod_hormone"; break; fi
  done
  if [ -z "$prefix" ]; then
    [ -x "$here/.venv/bin/python" ] || "$here/scripts/setup.sh"
    prefix="$here/.venv/bin" python="$here/.venv/bin/python"
  fi
fi
# The interpreter the package was installed for (the executables' shebang) runs the helper modules.
if [ -z "$python" ]; then
  python="$(sed -n '1s/^#!//p' "$prefix/sim_node")"
  case "$python" in *" "*|"") python=python3 ;; esac
fi
command_of() {  # command_of EXE: sets the array cmd to the command that runs EXE
  if [ "$use_ros2" = 1 ]; then cmd=(ros2 run hexapod_hormone "$1"); else cmd=("$prefix/$1"); fi
}

out="${out:-$PWD/runs/$(date +%Y%m%d-%H%M%S)-$mechanism}"
record="${record:-$out/record.csv}"
if [ -e "$record" ]; then
  echo "launch.sh: $record exists and a record is never overwritten: choose another --out or --record" >&2; exit 2
fi
{ mkdir -p "$(dirname "$record")" && mkdir -p "$out/logs"; } \
  || { echo "launch.sh: cannot create $(dirname "$record") or $out" >&2; exit 2; }
params="$out/params.yaml"
args=(--write "$params" --set "mechanism=$mechanism" --set "timing=$timing" --set "gui=$gui"
      --set "damage.schedule=$damage")
[ -n "$config" ] && args+=(--config "$config")
[ -n "$seed" ] && args+=(--set "seed=$seed")
[ "$duration" != 0 ] && args+=(--duration "$duration")   # refuses damage after the end
for s in "${sets[@]+"${sets[@]}"}"; do args+=(--set "$s"); done
"$python" -m hexapod_hormone.core.config "${args[@]}" || { rmdir "$out/logs" "$out" 2>/dev/null; exit 2; }

pids=() names=()
start() {  # start NAME EXE ARGS...: a background process logging to logs/NAME.log
  local name="$1"; shift
  command_of "$1"
  "${cmd[@]}" "${@:2}" >"$out/logs/$name.log" 2>&1 &
  pids+=($!) names+=("$name")
}
alive() {  # alive PID: running (a child that died stays a zombie until reaped: kill -0 still succeeds)
  # read from /proc without a fork where there is one: the loop below checks 11 processes five times
  # a second, and a `ps` per check took 5 ms of CPU, a quarter of a core in all on a 2-core host
  local s
  if [ -r "/proc/$$/stat" ]; then
    { read -r s < "/proc/$1/stat"; } 2>/dev/null || return 1
    s="${s##*) }"  # the state follows "(comm) ", and comm itself may hold ") "
    [ "${s%% *}" != Z ]
  else
    case "$(ps -o stat= -p "$1" 2>/dev/null)" in ''|Z*) return 1 ;; *) return 0 ;; esac
  fi
}
stopping=0
add_tree() {  # add_tree PID...: append the PIDs and their descendants to procs (read from /proc)
  local pid kids
  for pid in "$@"; do
    procs+=("$pid")
    kids=()  # (the file has no newline at its end, so read returns 1 even when it read the PIDs)
    [ -r "/proc/$pid/task/$pid/children" ] && { read -r -a kids < "/proc/$pid/task/$pid/children" || true; }
    [ "${#kids[@]}" -gt 0 ] && add_tree "${kids[@]}"
  done
  return 0
}
stop_all() {  # SIGTERM everything, SIGKILL what is left after 4 s
  # as a trap handler it can run in the middle of the monitoring loop: its variables must be its own
  local pid i running procs=()
  stopping=1
  trap '' INT TERM HUP  # ignored while stopping: bash must not die half-way and leave the nodes running
  # `ros2 run` starts the node as its child and may pass no SIGTERM on (ros2/ros2cli#895): signal both
  add_tree "${pids[@]}"
  for pid in "${procs[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for ((i = 0; i < 40; i++)); do
    running=0; for pid in "${procs[@]}"; do alive "$pid" && running=1; done
    [ "$running" = 0 ] && break; sleep 0.1 || true
  done
  for pid in "${procs[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
on_exit() {  # any other end of this script (an error, an untrapped signal) stops the nodes too
  [ "$stopping" = 1 ] && return
  trap '' PIPE  # its output may be a closed pipe (the caller is gone): a message must not end this
  stop_all
  echo "launch.sh: ended by an error or an unexpected signal; stopped every node" >&2 || true
}
trap 'stop_all' INT TERM HUP
trap on_exit EXIT

ros=(--ros-args --params-file "$params")
echo "launch.sh: $mechanism, $timing, duration ${duration}s, damage '${damage:-none}', domain ${ROS_DOMAIN_ID:-0} -> $out"
if [ "$use_ros2" = 1 ]; then echo "launch.sh: executables via ros2 run ($prefix)"; else echo "launch.sh: executables from $prefix"; fi
rec_args=(--out "$record"); [ "$duration" != 0 ] && rec_args+=(--duration "$duration")
command_of recorder
"${cmd[@]}" "${rec_args[@]}" "${ros[@]}" 2>&1 >"$out/logs/recorder.log" &
recorder=$!
pids+=("$recorder") names+=(recorder)

start hexapod_sim sim_node "${ros[@]}"
for leg in L1 L2 L3 R1 R2 R3; do start "cpg_$leg" cpg_node "${ros[@]}" -p "leg:=$leg"; done
start hormone_gland hormone_node "${ros[@]}"
start damage_injector damage_injector "${ros[@]}"
# Run until the recorder is done (end of --duration) or a signal. A node that exits is reported;
# the graph keeps running (lock-step holds until a replacement for a CPG node is started), unless
# the simulator died or a node refused its parameters (exit code 2).
status=0 reported=()
while [ "$stopping" = 0 ] && alive "$recorder"; do
  for i in "${!pids[@]}"; do
    if [ -z "${reported[$i]:-}" ] && ! alive "${pids[$i]}"; then
      reported[$i]=1
      wait "${pids[$i]}" 2>/dev/null && rc=0 || rc=$?
      [ "$stopping" = 1 ] && break
      echo "launch.sh: ${names[$i]} exited ($rc); see $out/logs/${names[$i]}.log" >&2
      tail -n 3 "$out/logs/${names[$i]}.log" >&2 || true
      if [ "${names[$i]}" = hexapod_sim ] || [ "$rc" = 2 ]; then status=1; break 2; fi
    fi
  done
  sleep 0.2 || true  # a Ctrl-C reaches sleep too
done
if [ "$stopping" = 0 ] && ! alive "$recorder"; then   # the recorder ended the run, or died
  wait "$recorder" 2>/dev/null && rc=0 || rc=$?
  [ "$rc" = 0 ] || { echo "launch.sh: recorder exited ($rc)" >&2; status=1; }
fi
[ "$stopping" = 0 ] && stop_all
steps=$(( $( { [ -f "$record" ] && wc -l < "$record"; } || echo 1) - 1 ))
summary="$out/summary.png"
if [ "$steps" -le 0 ] || ! "$python" -m hexapod_hormone.experiments.summary "$record" "$summary"; then
  echo "launch.sh: could not draw the summary" >&2; summary="none"
fi
echo "launch.sh: record $record ($(( steps > 0 ? steps : 0 )) steps), summary $summary"
exit "$status"
