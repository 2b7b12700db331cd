"""A one-node SLURM cluster on this machine (munge, slurmctld, slurmd; state in build/cluster/),
listening on 127.0.0.1 only. Each daemon it starts goes into the daemon ledger (daemons.py)."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
from pathlib import Path

from .common import ROOT, SetupError, as_root, log, run
from .daemons import Ledger, pid_from_file

CLUSTER = ROOT / "build" / "cluster"
CLUSTER_CONF = CLUSTER / "slurm.conf"


def cluster_env() -> dict:
    return dict(os.environ, SLURM_CONF=str(CLUSTER_CONF))


def cluster_node_state() -> str | None:
    """The node's state as sinfo reports it (idle, mixed, allocated...), or None if slurmctld does not answer."""
    if not CLUSTER_CONF.exists():
        return None
    try:
        probe = subprocess.run(["sinfo", "-h", "-N", "-o", "%T"], capture_output=True, text=True, env=cluster_env(),
                               timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    state = probe.stdout.strip().splitlines()
    return state[0].rstrip("*~#") if probe.returncode == 0 and state else None


def cluster_controller_conf() -> str | None:
    """The configuration file of the slurmctld that answers on this checkout's port (scontrol show
    config), or None if none answers: another checkout's cluster listens on the same port."""
    if not CLUSTER_CONF.exists():
        return None
    try:
        probe = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True, env=cluster_env(),
                               timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    for line in probe.stdout.splitlines():
        key, _, value = line.partition("=")
        if key.strip() == "SLURM_CONF":
            return value.strip()
    return None


def foreign_cluster() -> str | None:
    """What to tell the user when the controller on the port is another checkout's, else None."""
    conf = cluster_controller_conf()
    if conf is None or Path(conf).resolve() == CLUSTER_CONF.resolve():
        return None
    gone = "" if Path(conf).exists() else ", which no longer exists"
    return (f"the SLURM cluster on ports 6817 and 6818 is another checkout's (its configuration {conf}{gone}): stop "
            f"it (`python3 build.py cluster --stop` in that checkout, or `SLURM_CONF={CLUSTER_CONF} scontrol "
            "shutdown` here)")


def slurm_conf(host: str, cpus: int, memory_mb: int) -> str:
    state = lambda name: CLUSTER / name
    return f"""# Written by `python3 build.py cluster`: one node, this machine, on 127.0.0.1 only.
ClusterName=adaptive-shading
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmctldPort=6817
SlurmdPort=6818
# Bind to the node's own address (127.0.0.1), never to every interface.
CommunicationParameters=NoInAddrAny,NoCtldInAddrAny
AuthType=auth/munge
# A requeued task waits this long before it runs again (Slurm's default is 120 s).
AuthInfo=cred_expire=10
StateSaveLocation={state("state")}
SlurmdSpoolDir={state("spool")}
SlurmctldPidFile={state("slurmctld.pid")}
SlurmdPidFile={state("slurmd.pid")}
SlurmctldLogFile={state("slurmctld.log")}
SlurmdLogFile={state("slurmd.log")}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobRequeue=1
ReturnToService=2
MinJobAge=600
SlurmdTimeout=60
NodeName={host} NodeAddr=127.0.0.1 NodeHostname={host} CPUs={cpus} RealMemory={memory_mb} State=UNKNOWN
PartitionName=local Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""


def cluster_listening_beyond_loopback() -> list[str]:
    """The addresses slurmctld or slurmd listen on other than loopback (ss from iproute2)."""
    if shutil.which("ss") is None:
        return []
    sockets = subprocess.run(as_root(["ss", "-ltnpH"]), capture_output=True, text=True).stdout.splitlines()
    local = [line.split()[3] for line in sockets if "slurmctld" in line or "slurmd" in line]
    return [a for a in local if not (a.startswith("127.") or a.startswith("[::1]"))]


def port_in_use(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        return probe.connect_ex(("127.0.0.1", port)) == 0


MUNGE_PID = Path("/run/munge/munged.pid")


def start_munge() -> None:
    if subprocess.run(["sh", "-c", "munge -n | unmunge"], capture_output=True).returncode == 0:
        return
    log("starting munged")
    run(as_root(["install", "-d", "-o", "munge", "-g", "munge", "-m", "0755", "/run/munge"]))
    run(as_root(["runuser", "-u", "munge", "--", "/usr/sbin/munged"]))
    pid = pid_from_file(MUNGE_PID)
    if pid is not None:
        Ledger().record("munged", pid)


def stop() -> int:
    if cluster_node_state() is None:
        log("no cluster of this checkout is running")
        return 0
    foreign = foreign_cluster()
    if foreign is not None:
        log(f"no cluster of this checkout is running; {foreign}")
        return 0
    run(as_root(["scontrol", "shutdown"]), env=cluster_env())
    log("cluster stopped")
    return 0


def already_up() -> bool:
    state = cluster_node_state()
    if state is None:
        return False
    foreign = foreign_cluster()
    if foreign is not None:
        raise SetupError(f"{foreign}, and run this again")
    log(f"the cluster is already up: node {state}; export SLURM_CONF={CLUSTER_CONF}")
    return True


def clear_stale_daemons() -> None:
    """Daemons left by an earlier start (say, slurmd without its controller) go first."""
    stale = [CLUSTER / f"{daemon}.pid" for daemon in ("slurmctld", "slurmd") if (CLUSTER / f"{daemon}.pid").exists()]
    for pid_file in stale:
        subprocess.run(as_root(["pkill", "-F", pid_file]), capture_output=True)
    if stale:
        time.sleep(0.5)  # their ports free up
    busy = [port for port in (6817, 6818) if port_in_use(port)]
    if busy:
        raise SetupError(f"port(s) {', '.join(map(str, busy))} are in use, by another SLURM cluster or daemon: stop it "
                         "(`python3 build.py cluster --stop` in its checkout, or `scontrol shutdown`) and run this again")


def record_slurm_daemons() -> None:
    """Into the ledger, once they run (they write their pid files as they come up)."""
    ledger = Ledger()
    for daemon in ("slurmctld", "slurmd"):
        pid = pid_from_file(CLUSTER / f"{daemon}.pid")
        if pid is not None:
            ledger.record(daemon, pid)


def wait_for_node(host: str) -> int:
    deadline = time.monotonic() + 60
    state = None
    while time.monotonic() < deadline:
        state = cluster_node_state()
        if state in ("idle", "mixed", "allocated"):
            exposed = cluster_listening_beyond_loopback()
            if exposed:
                run(as_root(["scontrol", "shutdown"]), env=cluster_env())
                raise SetupError(f"the daemons listened on {', '.join(exposed)}, beyond localhost, so the cluster "
                                 f"was shut down: make `{host}` resolve to 127.0.0.1 (/etc/hosts) and start it again")
            log(f"cluster up: node {host} {state}, listening on 127.0.0.1 only; export SLURM_CONF={CLUSTER_CONF}")
            return 0
        time.sleep(0.5)
    raise SetupError(f"the node did not come up within 60 s (state {state}): see {CLUSTER}/slurmctld.log and "
                     "slurmd.log")


def start() -> int:
    if already_up():
        return 0
    host = socket.gethostname().split(".")[0]
    cpus = os.cpu_count() or 1
    memory_mb = int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20 * 0.9)
    for folder in ("state", "spool"):
        (CLUSTER / folder).mkdir(parents=True, exist_ok=True)
    CLUSTER_CONF.write_text(slurm_conf(host, cpus, memory_mb))
    start_munge()
    log(f"starting slurmctld and slurmd: one node {host}, {cpus} CPUs, {memory_mb} MB, on 127.0.0.1")
    clear_stale_daemons()
    for daemon in ("slurmctld", "slurmd"):
        run(as_root([daemon, "-f", CLUSTER_CONF]), env=cluster_env())
    try:
        return wait_for_node(host)
    finally:
        record_slurm_daemons()
