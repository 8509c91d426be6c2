"""The Slurm cluster of ``cluster/slurm/cluster.py``, started for real: a one-node Slurm
(Debian's ``slurm-wlm`` and ``munge``: munged, slurmctld and slurmd with a config written
here) in a network namespace of its own (``unshare --net``: its own loopback alone, no
route out, so nothing the daemons or Dask listen on is reachable from outside),
dask-jobqueue submitting two worker jobs to it, a small sweep run on them, and every daemon
stopped by its id."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.sweep.conftest import TINY

ROOT = Path(__file__).parents[2]

SLURM_CONF = """\
ClusterName=sandpic
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort=26817
SlurmdPort=26818
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={d}/run/munge.socket
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/run/slurmctld.pid
SlurmdPidFile={d}/run/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory=4000 State=UNKNOWN
PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""

JOBQUEUE = """\
jobqueue:
  slurm:
    name: sandpic-worker
    cores: 1
    processes: 1
    memory: 1GiB
    walltime: "00:10:00"
    interface: lo
    local-directory: {d}/work
    death-timeout: 60
    python: {python}
    log-directory: {d}/jobs
"""

#: Inside the namespace: loopback up, the daemons, the cluster, the sweep, then every
#: daemon stopped by the id in its pid file.
SCRIPT = """\
set -u
ip link set lo up
# an address beside 127.0.0.1, on this namespace's loopback: getaddrinfo(3) with
# AI_ADDRCONFIG, which the daemons ask, answers nothing where 127.0.0.1 is all there is
ip addr add 10.254.0.1/32 dev lo
export SLURM_CONF={d}/slurm.conf DASK_CONFIG={d}/jobqueue.yaml
munged --key-file={d}/munge.key --socket={d}/run/munge.socket \\
    --pid-file={d}/run/munged.pid --log-file={d}/log/munged.log --seed-file={d}/run/seed \\
    </dev/null >{d}/log/munged.out 2>&1
echo "munged $?"
slurmctld -f $SLURM_CONF </dev/null >{d}/log/slurmctld.out 2>&1
slurmd -f $SLURM_CONF </dev/null >{d}/log/slurmd.out 2>&1
echo "daemons $?"
for i in $(seq 50); do timeout 5 sinfo -h -o %t 2>/dev/null | grep -q idle && break; sleep 0.2; done
sinfo
{python} {root}/cluster/slurm/cluster.py --jobs 2 --port 0 > {d}/cluster.out 2>{d}/cluster.err &
cluster=$!
for i in $(seq 100); do grep -q '^scheduler tcp://' {d}/cluster.out && break; sleep 0.2; done
address=$(grep '^scheduler' {d}/cluster.out | cut -d' ' -f2 | tr -d ';')
echo "address $address"
squeue
timeout 150 {python} -m sandpic sweep run {work}/s.toml --scheduler $address --out {work}/out
echo "sweep exit $?"
squeue -h -o '%i %j %T'
kill -INT $cluster; timeout 60 tail --pid=$cluster -f /dev/null; wait $cluster
echo "cluster exit $?"
for name in slurmd slurmctld munged; do
    pid=$(cat {d}/run/$name.pid) && kill $pid && echo "stopped $name $pid"
done
sleep 1
"""


@pytest.fixture
def slurm_dir() -> Iterator[Path]:
    """A folder for the daemons that munged accepts: every folder above its socket must be
    open to all (pytest's own temporary folders are not)."""
    d = Path(tempfile.mkdtemp(prefix="sandpic-slurm-"))
    d.chmod(0o755)
    try:
        yield d
    finally:
        shutil.rmtree(d, ignore_errors=True)


def test_a_sweep_runs_on_worker_jobs_of_a_one_node_slurm(tmp_path: Path, slurm_dir: Path) -> None:
    missing = [t for t in ("slurmctld", "slurmd", "munged", "sbatch") if not shutil.which(t)]
    if missing:
        pytest.fail(f"needs Debian's slurm-wlm and munge for {missing} (./test installs them)")
    if os.geteuid() != 0:
        pytest.fail("a one-node Slurm in its own network namespace needs root")
    d = slurm_dir
    for sub in ("state", "spool", "log", "run", "work", "jobs"):
        (d / sub).mkdir(parents=True)
    (d / "munge.key").write_bytes(os.urandom(1024))
    (d / "munge.key").chmod(0o400)
    host = os.uname().nodename.split(".")[0]
    (d / "slurm.conf").write_text(SLURM_CONF.format(d=d, host=host, cpus=os.cpu_count() or 1))
    (d / "jobqueue.yaml").write_text(JOBQUEUE.format(d=d, python=sys.executable))
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "s.toml").write_text('scene = "tiny.toml"\n[grid]\nseed = [1, 2, 3, 4]\n')
    script = SCRIPT.format(d=d, python=sys.executable, root=ROOT, work=tmp_path)
    with (d / "script.out").open("w") as stdout, (d / "script.err").open("w") as stderr:
        subprocess.run(
            ["unshare", "--net", "--fork", "bash", "-c", textwrap.dedent(script)],
            stdin=subprocess.DEVNULL,
            stdout=stdout,
            stderr=stderr,
            timeout=280,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
    done = subprocess.CompletedProcess(
        [], 0, (d / "script.out").read_text(), (d / "script.err").read_text()
    )
    out = done.stdout + done.stderr
    logs = "\n".join(p.read_text() for p in sorted((d / "log").glob("*.log")))
    assert "sweep exit 0" in done.stdout, out + logs + (d / "cluster.err").read_text()
    assert re_address(done.stdout).startswith("tcp://127.0.0.1:")
    assert "4 of 4 runs stored, 0 failed" in done.stderr
    assert len(list((tmp_path / "out" / "runs").glob("*.h5"))) == 4
    jobs = list((d / "jobs").glob("*.err"))
    assert len(jobs) >= 2, out  # the two worker jobs ran under Slurm, each with its log
    assert "cluster exit 0" in done.stdout
    stopped = dict(
        line.split()[1:3] for line in done.stdout.splitlines() if line.startswith("stopped ")
    )
    assert sorted(stopped) == ["munged", "slurmctld", "slurmd"], out
    for name, pid in stopped.items():
        status = Path(f"/proc/{pid}/status")
        assert not status.exists() or "zombie" in status.read_text(), f"{name} ({pid}) runs"


def re_address(text: str) -> str:
    """The scheduler address the script printed."""
    return next(line.split()[1] for line in text.splitlines() if line.startswith("address "))
