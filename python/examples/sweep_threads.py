"""A beta x v sweep with concurrent.futures: loopy.run releases the GIL, so
threads run rings in parallel on every core.

    python sweep_threads.py --seconds 600 --workers 8 --out results.csv
"""

from concurrent.futures import ThreadPoolExecutor

import grid


def main() -> None:
    args = grid.arguments(__doc__)
    with ThreadPoolExecutor(max_workers=args.workers) as pool:
        rows = pool.map(lambda p: grid.run_point(p, args.cells, args.seconds), grid.points(args))
        grid.write(rows, args.out)


if __name__ == "__main__":
    main()
