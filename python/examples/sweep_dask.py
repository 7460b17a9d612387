"""The same beta x v sweep on a Dask cluster: here a LocalCluster on the
loopback; point `Client` at a scheduler's address to use a real cluster.

    pip install "dask[distributed]"
    python sweep_dask.py --seconds 600 --workers 4 --out results.csv
"""

from dask.distributed import Client, LocalCluster

import grid


def main() -> None:
    args = grid.arguments(__doc__)
    cluster = LocalCluster(
        n_workers=args.workers,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
    )
    with cluster, Client(cluster) as client:
        # The workers import grid.py from this folder.
        client.upload_file(grid.__file__)
        futures = client.map(
            grid.run_point, grid.points(args), cells=args.cells, seconds=args.seconds, pure=False
        )
        grid.write(client.gather(futures), args.out)


if __name__ == "__main__":
    main()
