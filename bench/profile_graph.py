"""Where the whole graph's time goes in fast mode: CPU of each process, and cProfile of each.

    tools/env.sh python bench/profile_graph.py                  # ebf_sinusoid, recorder on
    tools/env.sh python bench/profile_graph.py --no-record --cprofile --top 15

Runs the 100 s flight (``ebf_sinusoid``, fast mode) from the orchestrator, as
``bench_graph.py`` does, while a thread samples the CPU time (user + system, ``psutil``) of
every node process and of this process (the orchestrator and its monitor node) every 0.1 s.
Printed: the flight (first to last estimate at the monitor), and for each process the CPU
seconds it used during the flight, as a share of the flight and per sample (us). The sum
against the machine's cores says whether the graph is CPU-bound; the largest share says who.

``--cprofile`` runs each node under ``python -m cProfile`` instead (its module,
``ebf_identifier.nodes.<name>``) and prints, per node, the functions with the largest own
time; with ``--cpu`` the profiler's clock is the CPU time of the node's main thread, so that
time spent waiting for a core (4 processes on 2 cores) is not charged to the function that
was running. The profiler slows the Python code of the nodes, so its flight is longer: the
CPU figures of a run without it are the ones to compare.
"""

import argparse
import os
import pathlib
import pstats
import sys
import tempfile
import threading
import time

import psutil

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from ebf_identifier.graph import orchestrate  # noqa: E402
from ebf_identifier.graph import runner  # noqa: E402

DOMAIN = 79
NODES = ('plant_simulator', 'identifier', 'recorder')


class CpuSampler:
    """CPU seconds (user + system) of this process and its node children, sampled."""

    def __init__(self, period: float = 0.1):
        self.period = period
        self.samples: dict[str, list] = {}     # name -> [(monotonic, cpu s)]
        self._procs: dict[int, tuple[str, psutil.Process]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _name(self, proc: psutil.Process) -> str | None:
        try:
            argv = proc.cmdline()
        except psutil.Error:
            return None
        # the executable's basename (install/lib/ebf_identifier/<node>) or the module's
        words = {pathlib.PurePath(a).name for a in argv} | {a.rpartition('.')[2] for a in argv}
        return next((n for n in NODES if n in words), None)

    def _poll(self) -> None:
        me = psutil.Process()
        now = time.monotonic()
        t = me.cpu_times()
        self.samples.setdefault('orchestrator (monitor)', []).append((now, t.user + t.system))
        for child in me.children(recursive=True):
            if child.pid not in self._procs:
                name = self._name(child)
                if name is None:
                    continue
                self._procs[child.pid] = (name, child)
        for name, proc in self._procs.values():
            try:
                t = proc.cpu_times()
            except psutil.Error:
                continue
            self.samples.setdefault(name, []).append((now, t.user + t.system))

    def _run(self) -> None:
        while not self._stop.is_set():
            self._poll()
            time.sleep(self.period)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        return False

    def used(self, name: str, t0: float, t1: float) -> float:
        """CPU seconds of ``name`` between monotonic ``t0`` and ``t1`` (interpolated)."""
        points = self.samples.get(name, [])
        if len(points) < 2:
            return float('nan')

        def at(t):
            for (ta, ca), (tb, cb) in zip(points, points[1:]):
                if ta <= t <= tb:
                    return ca + (cb - ca) * (t - ta) / (tb - ta) if tb > ta else cb
            return points[0][1] if t < points[0][0] else points[-1][1]
        return at(t1) - at(t0)


#: a node's module under cProfile with the main thread's CPU time as its clock
_CPU_PROFILE = '''
import cProfile, runpy, sys, time
out, module = sys.argv[1], sys.argv[2]
sys.argv = [module] + sys.argv[3:]
profile = cProfile.Profile(time.thread_time)
try:
    profile.runcall(runpy.run_module, module, run_name='__main__', alter_sys=True)
except SystemExit:
    pass
finally:
    profile.dump_stats(out)
'''


def profiled_command(prof_dir: pathlib.Path, cpu: bool):
    """``ros2_run_command`` that runs a node's module under cProfile (``cpu``: timed by
    the CPU time of the node's main thread, else by the wall clock)."""
    def command(package, executable, argv=()):
        out = prof_dir / f'{executable}.prof'
        module = f'ebf_identifier.nodes.{executable}'
        if cpu:
            return [sys.executable, '-c', _CPU_PROFILE, str(out), module, *argv]
        return [sys.executable, '-m', 'cProfile', '-o', str(out), '-m', module, *argv]
    return command


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='ebf_sinusoid', help='scenario (ebf_sinusoid)')
    parser.add_argument('--no-record', action='store_true', help='without the recorder')
    parser.add_argument('--cprofile', action='store_true', help='each node under cProfile')
    parser.add_argument('--cpu', action='store_true',
                        help='with --cprofile: time by the CPU time of the main thread')
    parser.add_argument('--top', type=int, default=12, help='functions listed per node (12)')
    args = parser.parse_args(argv)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='profile_graph_'))
    if args.cprofile:
        runner.ros2_run_command = profiled_command(tmp, args.cpu)
    with CpuSampler() as cpu:
        result = orchestrate.run_scenario(args.scenario, mode='fast', out_root=tmp / 'runs',
                                          domain_id=DOMAIN, record=not args.no_record,
                                          echo=lambda *a: None)
    times = result.estimate_times
    t0, t1 = float(times[0]), float(times[-1])
    flight = t1 - t0
    n = len(times)
    print(f'{args.scenario}, fast mode, {"no recorder" if args.no_record else "recorder"}'
          f'{", nodes under cProfile" if args.cprofile else ""}: {n} estimates, flight '
          f'{flight:.2f} s ({(n - 1) / flight:.0f} samples/s), whole run {result.elapsed:.2f} s;'
          f' {psutil.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}')
    print(f'  {"process":24s} {"CPU s":>7s} {"of flight":>9s} {"us/sample":>10s}')
    total = 0.0
    for name in ('plant_simulator', 'identifier', 'recorder', 'orchestrator (monitor)'):
        used = cpu.used(name, t0, t1)
        if used != used:
            continue
        total += used
        print(f'  {name:24s} {used:7.2f} {used / flight:9.0%} {used / n * 1e6:10.0f}')
    print(f'  {"all":24s} {total:7.2f} {total / flight:9.0%} {total / n * 1e6:10.0f}')
    if args.cprofile:
        for name in NODES:
            path = tmp / f'{name}.prof'
            if not path.exists():
                continue
            print(f'--- {name}: largest own time (top {args.top})')
            pstats.Stats(str(path)).sort_stats('tottime').print_stats(args.top)
    return 0


if __name__ == '__main__':
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    sys.exit(main())
