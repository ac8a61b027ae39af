#!/usr/bin/env bash
# Give tests a real single-node Slurm cluster on this (Debian 12, root, no systemd) machine.
#
#   scripts/slurm-local.sh start    install if needed, start munged/slurmctld/slurmd, print READY
#   scripts/slurm-local.sh stop     stop the daemons this script started
#   scripts/slurm-local.sh status   print sinfo
#
# Exit codes: 0 ok, 1 failure, 3 "cannot install Slurm here" (stdout gets one `SKIP: ...` line;
# the caller turns that into a skipped test). Only stdout lines are SKIP:/READY/status output;
# apt and progress chatter go to stderr.
#
# Env: WB_SLURM_LOCAL=1 is required for `start` (it installs packages, writes /etc/slurm and
# starts daemons as root); without it `start` says SKIP. SLURM_LOCAL_CPUS=N advertises N CPUs instead of `nproc` (oversubscribes, so N array tasks
# can run at once on a small machine); slurmd is then told to trust slurm.conf over the hardware.
# SLURM_LOCAL_MIN_JOB_AGE=S keeps finished jobs visible to squeue/scontrol for S s (default 4,
# see MinJobAge below). Both are read by the daemons at start, so change them between stop/start.
set -euo pipefail

# Daemons and mungekey live in /usr/sbin, which a non-login shell may lack.
export PATH="/usr/local/sbin:/usr/sbin:/sbin:$PATH"

state_dir=/tmp/slurm-local            # pids of the daemons *we* started
conf=/etc/slurm/slurm.conf
marker='# Written by scripts/slurm-local.sh; it may overwrite this file.'
log_dir=/var/log/slurm
ctld_spool=/var/spool/slurmctld
slurmd_spool=/var/spool/slurmd
host=$(hostname -s)

# Exit code 3 means "skip"; make sure no stray failing command (set -e) can produce it by accident.
skipping=
trap 'rc=$?; if [[ $rc -eq 3 && -z $skipping ]]; then exit 1; fi' EXIT

log() { echo "slurm-local: $*" >&2; }
# `command -v` alone also returns a non-executable file if it finds nothing better; insist on -x.
have() { local p; p=$(command -v "$1") && [[ -f $p && -x $p ]]; }
skip() { skipping=1; echo "SKIP: $*"; exit 3; }
die() { log "$*"; exit 1; }

# ---------------------------------------------------------------------------------------------
# pid bookkeeping: a pid counts only if the process still exists, has the expected name (so a
# stale pid file can never make us signal an unrelated process) and is not a zombie: PID 1 on
# this VM reaps orphans only every second or so, so a killed daemon lingers as <defunct>.
alive() { # alive NAME PID
  [[ -n ${2:-} && $(cat "/proc/$2/comm" 2>/dev/null) == "$1" ]] || return 1
  [[ $(ps -o stat= -p "$2" 2>/dev/null) != Z* ]]
}
recorded_pid() { cat "$state_dir/$1.pid" 2>/dev/null || true; }
# Any running process with exactly this name (ours or not).
running_pid() { pidof -s "$1" 2>/dev/null || true; }

# Wait for a daemon's own pid file (they fork, so $! is not the daemon), then record it.
record_from_pidfile() { # record_from_pidfile NAME PIDFILE
  local name=$1 pidfile=$2 pid= i
  for ((i = 0; i < 100; i++)); do
    pid=$(cat "$pidfile" 2>/dev/null || true)
    alive "$name" "$pid" && { echo "$pid" >"$state_dir/$name.pid"; return 0; }
    sleep 0.1
  done
  return 1
}

show_logs() {
  local f
  for f in "$log_dir/slurmctld.log" "$log_dir/slurmd.log" /var/log/munge/munged.log; do
    [[ -r $f ]] || continue
    echo "----- last lines of $f -----" >&2
    tail -n 25 "$f" >&2
  done
}

# ---------------------------------------------------------------------------------------------
install_slurm() {
  local missing= t
  for t in sbatch sinfo scontrol slurmctld slurmd munged; do
    have "$t" || missing+=" $t"
  done
  [[ -z $missing ]] && return 0

  [[ $(id -u) -eq 0 ]] || skip "Slurm not installed (missing:$missing) and not root to install it"
  have apt-get || skip "Slurm not installed (missing:$missing) and no apt-get"
  log "installing slurm-wlm and munge (missing:$missing)..."

  # Package postinsts would try to start the daemons via invoke-rc.d; we start them ourselves
  # (and want `stop` to own them), so forbid service starts during the install if nothing does yet.
  local policy=/usr/sbin/policy-rc.d added_policy=
  if [[ ! -e $policy ]]; then
    printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 755 "$policy" && added_policy=1
  fi

  local out rc=0
  apt_install() {
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge 2>&1
  }
  out=$(apt_install) || rc=$?
  # Only refresh the package lists when the install failed for want of them.
  if [[ $rc -ne 0 ]] && grep -qE 'Unable to locate package|has no installation candidate|Failed to fetch' <<<"$out"; then
    echo "$out" >&2
    log "apt-get install failed, running apt-get update and retrying"
    apt-get update >&2 || true
    rc=0; out=$(apt_install) || rc=$?
  fi
  echo "$out" >&2
  [[ -n $added_policy ]] && rm -f "$policy"
  [[ $rc -eq 0 ]] || skip "apt-get install slurm-wlm munge failed (exit $rc): $(grep -E '^E:' <<<"$out" | head -n1)"

  for t in sbatch slurmctld slurmd munged; do
    have "$t" || skip "installed slurm-wlm/munge but '$t' is still missing"
  done
}

# ---------------------------------------------------------------------------------------------
start_munge() {
  local key=/etc/munge/munge.key
  if [[ ! -s $key ]]; then
    log "creating munge key"
    mkdir -p /etc/munge
    if have mungekey; then
      mungekey --create --keyfile="$key" --force
    else
      dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
    fi
  fi
  # munged refuses keys/dirs with loose permissions or the wrong owner.
  chown munge:munge "$key" && chmod 0400 "$key"
  install -d -o munge -g munge -m 0700 /etc/munge /var/lib/munge /var/log/munge
  install -d -o munge -g munge -m 0755 /run/munge   # socket dir; normally made by systemd-tmpfiles

  if [[ -n $(running_pid munged) ]]; then
    log "munged already running (pid $(running_pid munged)); using it"
    return 0
  fi
  # munged daemonises itself; it must run as the key's owner. --force removes a stale socket left
  # by a killed munged.
  runuser -u munge -- munged --force || { show_logs; die "munged failed to start"; }
  record_from_pidfile munged /run/munge/munged.pid || die "munged did not start"
  # Round trip proves the socket works before slurm depends on it.
  munge -n | unmunge >/dev/null || die "munge/unmunge round trip failed"
}

# ---------------------------------------------------------------------------------------------
conf_changed=
write_conf() {
  if [[ -e $conf ]] && ! grep -qxF "$marker" "$conf"; then
    log "$conf was not written by this script; leaving it alone and using it as is"
    return 0
  fi
  local cpus min_job_age mem_total mem extra=
  cpus=${SLURM_LOCAL_CPUS:-$(nproc)}
  min_job_age=${SLURM_LOCAL_MIN_JOB_AGE:-4}
  # config_overrides: don't drain the node when it advertises more CPUs than it has.
  [[ -n ${SLURM_LOCAL_CPUS:-} ]] && extra="SlurmdParameters=config_overrides"
  mem_total=$(free -m | awk '/^Mem:/ {print $2}')
  # slurmd drains a node whose RealMemory exceeds what it measures, so stay below the total.
  mem=$((mem_total * 95 / 100))

  mkdir -p /etc/slurm
  local tmp
  tmp=$(mktemp /etc/slurm/.slurm.conf.XXXXXX)
  cat >"$tmp" <<EOF
$marker
# Single-node test cluster: this machine is controller and only compute node.
ClusterName=local
SlurmctldHost=$host(127.0.0.1)
# We are root and there is no slurm account setup worth having for a throwaway cluster.
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$ctld_spool
SlurmdSpoolDir=$slurmd_spool
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$log_dir/slurmctld.log
SlurmdLogFile=$log_dir/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# No systemd / cgroup delegation here: track processes by parent pid, no task confinement.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
# Allocate per core so array tasks run side by side, one per core.
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
# A node that was down (e.g. after a restart) comes back as soon as slurmd registers.
ReturnToService=2
# Keep tests snappy.
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
# sbatch --wait polls after 2 s and then multiplies its sleep by 4 (up to 32 s) while the sleep is
# below MinJobAge/2; MinJobAge=4 keeps it polling every 2 s, so short test jobs return fast.
# Price: finished jobs vanish from squeue/scontrol about 4 s after they end (no accounting here).
MinJobAge=$min_job_age
KillWait=5
$extra
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  chmod 644 "$tmp"
  if cmp -s "$tmp" "$conf"; then
    rm -f "$tmp"
  else
    mv -f "$tmp" "$conf"
    conf_changed=1
  fi
}

# ---------------------------------------------------------------------------------------------
node_states() { sinfo -h -N -o '%N %T' 2>/dev/null || true; }

# After a controller restart the node's state (e.g. idle) is restored from StateSaveLocation
# before slurmd has said hello, so "idle" alone is not proof. If we just started slurmd, also
# require that the controller has seen its registration (SlurmdStartTime is set from it).
slurmd_registered() {
  [[ -z ${slurmd_started_at:-} ]] && return 0
  local t
  t=$(scontrol show node "$1" -o 2>/dev/null | grep -o 'SlurmdStartTime=[^ ]*' | cut -d= -f2) || return 1
  [[ -n $t && $t != None ]] || return 1
  (($(date -d "$t" +%s 2>/dev/null || echo 0) >= slurmd_started_at - 1))
}

slurmd_started_at=
start_slurm() {
  mkdir -p "$log_dir" "$ctld_spool" "$slurmd_spool"

  if alive slurmctld "$(recorded_pid slurmctld)" || [[ -n $(running_pid slurmctld) ]]; then
    log "slurmctld already running; not restarting it"
    [[ -z $conf_changed ]] || log "warning: $conf changed but running daemons keep the old one; run stop, then start"
  else
    # Without -D both daemons fork into the background and write their pid files.
    slurmctld || { show_logs; die "slurmctld failed to start"; }
    record_from_pidfile slurmctld /run/slurmctld.pid || { show_logs; die "slurmctld exited right after start"; }
  fi

  if alive slurmd "$(recorded_pid slurmd)" || [[ -n $(running_pid slurmd) ]]; then
    log "slurmd already running; not restarting it"
  else
    slurmd_started_at=$(date +%s)
    slurmd || { show_logs; die "slurmd failed to start"; }
    record_from_pidfile slurmd /run/slurmd.pid || { show_logs; die "slurmd exited right after start"; }
  fi
}

wait_ready() {
  local deadline=$((SECONDS + 60)) states name st all_idle last_resume=-100
  while ((SECONDS < deadline)); do
    states=$(node_states)
    if [[ -n $states ]]; then
      all_idle=1
      while read -r name st; do
        [[ $st == idle ]] && slurmd_registered "$name" || all_idle=
        # A node remembered as down/drained (stale state, an earlier failed start) needs a nudge;
        # only once every few seconds so we don't hammer slurmctld.
        if [[ $st =~ ^(down|drain) ]] && ((SECONDS - last_resume >= 5)); then
          log "node $name is $st; resuming it"
          scontrol update nodename="$name" state=resume >&2 || true
          last_resume=$SECONDS
        fi
      done <<<"$states"
      if [[ -n $all_idle ]]; then
        echo READY
        return 0
      fi
    fi
    sleep 1
  done
  log "cluster not idle after 60 s; sinfo says: $(node_states | tr '\n' ' ')"
  scontrol show node >&2 2>/dev/null || true
  show_logs
  exit 1
}

# ---------------------------------------------------------------------------------------------
stop_one() { # stop_one NAME: SIGTERM the recorded daemon, wait, SIGKILL if it lingers
  local name=$1 pid i
  pid=$(recorded_pid "$name")
  if alive "$name" "$pid"; then
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 100; i++)); do
      alive "$name" "$pid" || break
      sleep 0.1
    done
    if alive "$name" "$pid"; then
      log "$name (pid $pid) ignored SIGTERM; killing it"
      kill -KILL "$pid" 2>/dev/null || true
    fi
    log "stopped $name (pid $pid)"
  fi
  rm -f "$state_dir/$name.pid"
}

cmd_start() {
  # Installing packages, writing /etc/slurm and starting daemons changes the machine outside the
  # checkout: only when asked (CI asks, in .ci/run).
  [[ ${WB_SLURM_LOCAL:-} == 1 ]] || skip "the local Slurm cluster changes the machine (apt, /etc/slurm, daemons); set WB_SLURM_LOCAL=1 to allow it"
  install_slurm
  [[ $(id -u) -eq 0 ]] || die "start needs root (daemons run as root / munge)"
  mkdir -p "$state_dir"
  start_munge
  write_conf
  start_slurm
  wait_ready
}

cmd_stop() {
  # Reverse order of start: compute daemon, controller, then authentication.
  stop_one slurmd
  stop_one slurmctld
  stop_one munged
}

cmd_status() {
  have sinfo || die "sinfo not installed"
  sinfo
}

case ${1:-} in
  start) cmd_start ;;
  stop) cmd_stop ;;
  status) cmd_status ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 1 ;;
esac
