"""A sweep scaled out with Dask: each task runs one shard with ``ergc.sweep_csv(..., shard=(i, n))``
and the shards are merged with ``ergc.merge_sweeps`` into the very ``sweep.csv`` that
``ergc sweep`` writes on one machine.

    python crates/ergc-python/examples/dask_sweep.py specs/paper/narrow_passage.stl gap=0.2:2:10

Here the cluster is a ``dask.distributed.LocalCluster``; on a real cluster, connect the same
``Client`` to its scheduler instead (``Client("tcp://scheduler:8786")``, or a
``dask_jobqueue.SLURMCluster``) — nothing else changes, as long as the workers can read the
mission file or are given the loaded mission (an ``ergc.Mission`` pickles as its source).
"""

import sys

import numpy as np

import ergc


def sweep_on(client, mission, grid, shards, threads=1):
    """The whole sweep's ``sweep.csv`` text, computed as ``shards`` Dask tasks."""
    # Each task runs on a worker (the GIL is released while the shard runs); the mission is
    # pickled as its source text and loaded again there.
    futures = [client.submit(ergc.sweep_csv, mission, grid, shard=(i, shards), threads=threads, pure=False) for i in range(shards)]
    return ergc.merge_sweeps(client.gather(futures))


def main(path, grid, shards=4, workers=2):
    from dask.distributed import Client, LocalCluster

    mission = ergc.load(path)
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            return sweep_on(client, mission, grid, shards)


def parse_grid(arg):
    name, spec = arg.split("=", 1)
    if ":" in spec:
        lo, hi, steps = spec.split(":")
        lo, hi, steps = float(lo), float(hi), int(steps)
        # The values `ergc sweep --param NAME=LO:HI:STEPS` runs, bit for bit (numpy's linspace
        # rounds differently in the last bit).
        return name, np.array([lo + (hi - lo) * i / (steps - 1) for i in range(steps)] if steps > 1 else [lo])
    return name, np.array([float(v) for v in spec.split(",")])


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    grid = dict(parse_grid(a) for a in sys.argv[2:])
    sys.stdout.write(main(sys.argv[1], grid))
