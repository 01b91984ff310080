"""`python -m tools.cli`: the epg command line."""
import sys

from tools.cli import main

if __name__ == "__main__":  # not when a spawned process (Dask worker, multiprocessing) re-imports it
    sys.exit(main())
