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
  --damage SCHED    timed damage "T:LEGS;..." or none    (without --config "30:R2,L3", or R2,L3 at
                                                          half a run shorter than 60 s; with
                                                          --config the file's damage.schedule)
  --seed N          run seed                             (default from the config)
  --timing T        lockstep | realtime                  (default lockstep)
  --gui             open the PyBullet window
  --domain-id N     ROS_DOMAIN_ID for this run, 0..232   (default: inherited, else 0)
  --config FILE     parameters file                      (default: the package's config/hexapod.yaml;
                                                          its values stand where no option is given)
  --out DIR         run folder, new or without a run     (default ./runs/<date>-<mechanism>)
  --record FILE     CSV record path                      (default <run folder>/record.csv)
  --set KEY=VALUE   any other config key, repeatable (e.g. --set hormone.gamma=0.001)
EOF
}
fail() { echo "launch.sh: $*" >&2; exit 2; }

# the options' values, empty where not given (the parameters file's values then stand)
mechanism="" duration=60 damage="" seed="" timing="" gui="" config="" out="" record="" sets=()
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
    --set)
      key="${2%%=*}"
      case "$key" in
        mechanism|timing|gui|seed) fail "--set $key: use --$key" ;;
        damage.schedule) fail "--set $key: use --damage" ;;
      esac
      sets+=("$2") ;;
  esac
  shift 2
done
if ! [[ "$duration" =~ ^([0-9]+[.]?[0-9]*|[.][0-9]+)$ ]]; then
  fail "--duration must be a number of seconds (0 = until Ctrl-C), got '$duration'"
fi
[[ "$duration" =~ ^0*[.]?0*$ ]] && duration=0
if ! [[ "${ROS_DOMAIN_ID:-0}" =~ ^[0-9]{1,3}$ ]] || [ "$((10#${ROS_DOMAIN_ID:-0}))" -gt 232 ]; then
  fail "the domain id must be an integer from 0 to 232 (where Fast DDS' ports end), got '${ROS_DOMAIN_ID}'"
fi
if [ -z "$damage" ] && [ -z "$config" ]; then  # the default: R2,L3 at 30 s, or at half a shorter run
  damage="$(awk -v d="$duration" 'BEGIN { h = (d > 0 && d / 2 < 30) ? int(d * 5) / 10 : 30; printf "%g:R2,L3", h }')"
  [[ "$damage" == 0:* ]] && damage=none
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

# How to start an executable: `ros2 run` when a ros2 CLI knows the package, else an installed
# prefix on AMENT_PREFIX_PATH, else this checkout's .venv (created on first use, or again when a
# set-up was cut short: setup.sh writes its stamp last).
use_ros2=0 prefix="" python=""
if command -v ros2 >/dev/null 2>&1 && ros2 pkg prefix hexapod_hormone >/dev/null 2>&1; then
  use_ros2=1 prefix="$(ros2 pkg prefix hexapod_hormone)/lib/hexapod_hormone"
else
  IFS=: read -r -a prefixes <<< "${AMENT_PREFIX_PATH:-}"
  for p in "${prefixes[@]+"${prefixes[@]}"}"; do
    if [ -x "$p/lib/hexapod_hormone/sim_node" ]; then prefix="$p/lib/hexapod_hormone"; break; fi
  done
  if [ -z "$prefix" ]; then
    [ -f "$here/setup.py" ] || fail "no hexapod_hormone executables found: source the workspace's install/setup.bash first"
    { [ -x "$here/.venv/bin/python" ] && [ -f "$here/.venv/.requirements.sha256" ]; } || "$here/scripts/setup.sh"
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

# Merge and check the parameters before anything is created: a refused value, or a stop before the
# nodes start, leaves nothing behind (the traps below replace these once the run folder exists).
merged=""
trap 'rm -f "$merged"' EXIT
trap 'exit 130' INT; trap 'exit 143' TERM; trap 'exit 129' HUP
merged="$(mktemp "${TMPDIR:-/tmp}/hexapod_params.XXXXXX")"
args=(--write "$merged" --print mechanism,timing,gui,damage.schedule)
[ -n "$config" ] && args+=(--config "$config")
for key in mechanism timing gui seed; do [ -n "${!key}" ] && args+=(--set "$key=${!key}"); done
if [ "$damage" = none ]; then args+=(--set "damage.schedule="); elif [ -n "$damage" ]; then args+=(--set "damage.schedule=$damage"); fi
[ "$duration" != 0 ] && args+=(--duration "$duration")   # refuses damage after the end
for s in "${sets[@]+"${sets[@]}"}"; do args+=(--set "$s"); done
effective="$("$python" -m hexapod_hormone.core.config "${args[@]}")" || exit 2
read -r mechanism timing gui schedule <<< "$effective"  # the schedule last: it may hold spaces
if [ "$gui" = true ] && ! problem="$("$python" -m hexapod_hormone.sim.display 2>&1)"; then
  problem="${problem##*$'\n'}"      # the reason is the last line (libX11 may have printed before it)
  fail "${problem#\[ERROR\] }"   # no X display, or one that refuses a connection
fi
out="${out:-$PWD/runs/$(date +%Y%m%d-%H%M%S)-$mechanism}"
record="${record:-$out/record.csv}"
params="$out/params.yaml"
made=()   # the outermost directories make_dir created, removed again if the run cannot start
make_dir() {  # make_dir DIR: mkdir -p DIR
  local top="$1"
  while [ ! -e "$(dirname "$top")" ]; do top="$(dirname "$top")"; done
  [ -e "$top" ] || made+=("$top")
  mkdir -p "$1"
}
unmake_dirs() {  # only the empty directories make_dir left: nothing else was written yet
  local dir
  for dir in "${made[@]+"${made[@]}"}"; do find "$dir" -depth -type d -empty -delete 2>/dev/null || true; done
}
problem=""
if [ -e "$record" ]; then problem="$record exists and a record is never overwritten: choose another --out or --record"
elif [ -e "$params" ] || [ -e "$out/logs" ]; then problem="$out already holds a run (params.yaml, logs/): choose another --out"
elif ! make_dir "$out/logs"; then problem="cannot create the run folder $out"
elif ! make_dir "$(dirname "$record")"; then problem="cannot create $(dirname "$record") for --record"
fi
if [ -n "$problem" ]; then unmake_dirs; fail "$problem"; fi
mv "$merged" "$params"
chmod "$(printf '%o' $((0666 & ~0$(umask))))" "$params"   # mktemp made it private; the run's other files are not

pids=() names=()
start() {  # start NAME EXE ARGS...: a background process logging to logs/NAME.log
  local name="$1"; shift
  [ "$stop_requested" = 0 ] || return 0   # a stop came while starting: start nothing more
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
# While the processes start, a stop only sets a flag: a trap that ran between a fork and the line
# that records its PID would miss that process, and the script would go on starting the others.
stop_requested=0
trap 'stop_requested=1' INT TERM HUP
trap on_exit EXIT

ros=(--ros-args --params-file "$params")
echo "launch.sh: $mechanism, $timing, duration ${duration}s, damage '${schedule:-none}', domain ${ROS_DOMAIN_ID:-0} -> $out"
if [ "$use_ros2" = 1 ]; then echo "launch.sh: executables via ros2 run ($prefix)"; else echo "launch.sh: executables from $prefix"; fi
rec_args=(--out "$record"); [ "$duration" != 0 ] && rec_args+=(--duration "$duration")
command_of recorder  # its status line to the terminal (stderr), its ROS log to logs/recorder.log
RCUTILS_LOGGING_USE_STDOUT=1 "${cmd[@]}" "${rec_args[@]}" "${ros[@]}" 2>&1 >"$out/logs/recorder.log" &
recorder=$!
pids+=("$recorder") names+=(recorder)

start hexapod_sim sim_node "${ros[@]}"
for leg in L1 L2 L3 R1 R2 R3; do start "cpg_$leg" cpg_node "${ros[@]}" -p "leg:=$leg"; done
start hormone_gland hormone_node "${ros[@]}"
start damage_injector damage_injector "${ros[@]}"
trap 'stop_all' INT TERM HUP
[ "$stop_requested" = 0 ] || stop_all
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
  echo "launch.sh: could not draw the summary" >&2 || true; summary="none"
fi
# (|| true: after a closed terminal's SIGHUP the output is gone, and the run still ended cleanly)
echo "launch.sh: record $record ($(( steps > 0 ? steps : 0 )) steps), summary $summary" || true
exit "$status"
